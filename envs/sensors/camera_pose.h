// Body poses for cameras on the host: looking from a point at a target, the default poses of a
// batch (each env at its scenario start looking at its goal), and the check that a pose array
// read from a file is usable. Poses are float (x, y, z, qw, qx, qy, qz), body to world.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "envs/world_batch.h"
#include "kernels/core/vec3.h"

namespace aerobatch {

constexpr int kPoseFloats = 7;

// The pose at `from_m` whose body +x axis points at `to_m`: yaw about world z, then pitch about
// the yawed body y (nose up toward a higher target), no roll, so body +z stays in the vertical
// plane through the view direction. atan2, sin and cos run here, on the host, in double; the
// result is an input to the kernels (stored as a quaternion). from == to gives the identity
// rotation.
std::array<float, kPoseFloats> pose_looking_at(Vec3 from_m, Vec3 to_m);

// (N * 7) host floats: env e at info[e].scenario.start_m looking at its goal_m.
std::vector<float> scenario_start_poses(const WorldBatch& batch);

// Throws InputError(field, what + detail, allowed) unless `poses` holds n_envs rows of 7 finite
// floats whose quaternions have norms within 1e-3 of 1. `what` names the source (a quoted path).
void validate_poses(const std::vector<float>& poses, int64_t n_envs, const std::string& field,
                    const std::string& what);

}  // namespace aerobatch
