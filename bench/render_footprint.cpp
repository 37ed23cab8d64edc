#include "bench/render_footprint.h"

#include <algorithm>
#include <cstdint>
#include <vector>

#include "bench/recording_load.h"
#include "kernels/trace/esdf_field.h"

namespace aerobatch::bench {

RenderFootprint render_footprint(const EsdfBatchView& field, const float* poses_world_body,
                                 const DepthRenderConfig& config, const CellBoundBatchView& bound,
                                 int64_t envs) {
  DepthRenderParams params = depth_render_params(config, field.resolution_m, 0, 0);
  params.bound = bound;
  const Vec3 lo = grid_centres_low_m(field), hi = grid_centres_high_m(field);
  const int64_t images = std::min(envs, field.n_envs) * params.cameras;
  const size_t n = static_cast<size_t>(images);
  std::vector<int64_t> float_loads(n), code_loads(n), float_sectors(n), code_sectors(n);
  std::vector<int64_t> ray_sectors(n);  // summed over the image's rays
#pragma omp parallel for schedule(dynamic)
  for (int64_t image = 0; image < images; ++image) {
    const int64_t env = image / params.cameras;
    LoadRecorder r;
    r.watch(field.distance_m + env * field.shape.voxels(),
            bound.code ? bound.env(env, field.shape) : nullptr, field.shape.voxels());
    r.keep_trail = true;
    active_recorder = &r;
    const int32_t cam = int32_t(image - env * params.cameras);
    const float* q = poses_world_body + env * 7;
    const RigidTransform T = pose_from_floats(q[0], q[1], q[2], q[3], q[4], q[5], q[6]);
    const EsdfEnvField<RecordingLoad> exact = esdf_env_field<RecordingLoad>(field, env);
    for (int32_t v = 0; v < params.height; ++v)
      for (int32_t u = 0; u < params.width; ++u) {
        render_depth_pixel_on<RecordingLoad, RecordingByteLoad>(exact, field.shape, lo, hi, T,
                                                                params, env, cam, u, v);
        ray_sectors[size_t(image)] += r.take_trail();
      }
    float_loads[size_t(image)] = r.float_loads;
    code_loads[size_t(image)] = r.code_loads;
    float_sectors[size_t(image)] = LoadRecorder::count(r.float_seen);
    code_sectors[size_t(image)] = LoadRecorder::count(r.code_seen);
    active_recorder = nullptr;
  }
  RenderFootprint f;
  f.images = images;
  f.rays = images * params.height * params.width;
  double fl = 0, cl = 0, fs = 0, cs = 0, rs = 0;  // summed in image order: the same every run
  for (size_t i = 0; i < n; ++i)
    fl += double(float_loads[i]), cl += double(code_loads[i]), fs += double(float_sectors[i]),
        cs += double(code_sectors[i]), rs += double(ray_sectors[i]);
  if (f.rays > 0) {
    f.float_bytes_per_ray = 4.0 * fl / double(f.rays);
    f.code_bytes_per_ray = cl / double(f.rays);
    f.sectors_per_ray = rs / double(f.rays);
    f.float_sectors_per_image = fs / double(images);
    f.code_sectors_per_image = cs / double(images);
  }
  return f;
}

}  // namespace aerobatch::bench
