#include "envs/sensors/camera_pose.h"

#include <cmath>
#include <cstdio>

#include "host/error.h"

namespace aerobatch {

std::array<float, kPoseFloats> pose_looking_at(Vec3 from_m, Vec3 to_m) {
  const double dx = double(to_m.x) - from_m.x, dy = double(to_m.y) - from_m.y,
               dz = double(to_m.z) - from_m.z;
  const double horizontal = std::sqrt(dx * dx + dy * dy);
  const double yaw = (dx == 0.0 && dy == 0.0) ? 0.0 : std::atan2(dy, dx);
  const double pitch_up = (horizontal == 0.0 && dz == 0.0) ? 0.0 : std::atan2(dz, horizontal);
  // q = q_z(yaw) * q_y(-pitch_up): a rotation by +theta about y turns +x toward -z
  const double cy = std::cos(0.5 * yaw), sy = std::sin(0.5 * yaw);
  const double cp = std::cos(-0.5 * pitch_up), sp = std::sin(-0.5 * pitch_up);
  const double qw = cy * cp, qx = -sy * sp, qy = cy * sp, qz = sy * cp;
  return {from_m.x, from_m.y, from_m.z, float(qw), float(qx), float(qy), float(qz)};
}

std::vector<float> scenario_start_poses(const WorldBatch& batch) {
  std::vector<float> poses;
  poses.reserve(size_t(batch.size()) * kPoseFloats);
  for (const WorldInfo& w : batch.info()) {
    const std::array<float, kPoseFloats> p = pose_looking_at(w.scenario.start_m, w.scenario.goal_m);
    poses.insert(poses.end(), p.begin(), p.end());
  }
  return poses;
}

void validate_poses(const std::vector<float>& poses, int64_t n_envs, const std::string& field,
                    const std::string& what) {
  const std::string allowed =
      "float32 (N, 7) rows x, y, z, qw, qx, qy, qz: finite, quaternion norm within 1e-3 of 1";
  if (int64_t(poses.size()) != n_envs * kPoseFloats)
    throw InputError(field, what + " with " + std::to_string(poses.size()) + " floats", allowed);
  for (int64_t e = 0; e < n_envs; ++e) {
    const float* p = poses.data() + e * kPoseFloats;
    for (int i = 0; i < kPoseFloats; ++i)
      if (!std::isfinite(p[i]))
        throw InputError(
            field,
            what + " row " + std::to_string(e) + " column " + std::to_string(i) + " not finite",
            allowed);
    const double n = std::sqrt(double(p[3]) * p[3] + double(p[4]) * p[4] + double(p[5]) * p[5] +
                               double(p[6]) * p[6]);
    if (!(std::fabs(n - 1.0) <= 1e-3)) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.6g", n);
      throw InputError(field, what + " row " + std::to_string(e) + " quaternion norm " + buf,
                       allowed);
    }
  }
}

}  // namespace aerobatch
