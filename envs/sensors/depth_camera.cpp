#include "envs/sensors/depth_camera.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "host/error.h"
#include "host/memory.h"
#include "host/parallel_for.h"
#include "kernels/trace/esdf_field.h"

namespace aerobatch {

namespace {

constexpr int32_t kMaxImageEdge = 16384;

// One thread per ray, ray = ((env * cameras + cam) * H + v) * W + u: the portable reference.
struct PortableDepthBody {
  EsdfBatchView field;
  Vec3 box_lo_m, box_hi_m;
  const float* poses;  // (n_envs, 7)
  DepthRenderParams params;
  DepthOutputs out;

  AB_HD void operator()(int64_t ray) const {
    const int64_t w = params.width, h = params.height;
    const int64_t row = ray / w;
    const int32_t u = int32_t(ray - row * w);
    const int64_t image = row / h;
    const int32_t v = int32_t(row - image * h);
    const int64_t env = image / params.cameras;
    const int32_t cam = int32_t(image - env * params.cameras);
    const float* q = poses + env * 7;
    const RigidTransform T_world_body = pose_from_floats(q[0], q[1], q[2], q[3], q[4], q[5], q[6]);
    const DepthPixel px = render_depth_pixel_on(esdf_env_field(field, env), field.shape, box_lo_m,
                                                box_hi_m, T_world_body, params, env, cam, u, v);
    out.depth_m[ray] = px.value_m;
    if (out.status) out.status[ray] = px.status;
    if (out.samples) out.samples[ray] = px.samples;
    if (out.bound_samples) out.bound_samples[ray] = px.bound_samples;
  }
};

std::string text(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

bool finite_nonnegative(float v) { return std::isfinite(v) && v >= 0.0f; }

void validate_camera(const DepthCamera& c, const std::string& name) {
  const PinholeIntrinsics& k = c.intrinsics;
  if (k.width < 1 || k.width > kMaxImageEdge)
    throw InputError("--width", std::to_string(k.width),
                     "an integer in [1, " + std::to_string(kMaxImageEdge) + "] (pixels)");
  if (k.height < 1 || k.height > kMaxImageEdge)
    throw InputError("--height", std::to_string(k.height),
                     "an integer in [1, " + std::to_string(kMaxImageEdge) + "] (pixels)");
  if (!(std::isfinite(k.fx_px) && k.fx_px > 0.0f && std::isfinite(k.fy_px) && k.fy_px > 0.0f))
    throw InputError(name + ".fx/fy", text(k.fx_px) + ", " + text(k.fy_px),
                     "finite focal lengths > 0 (pixels)");
  if (!(std::isfinite(k.cx_px) && std::isfinite(k.cy_px)))
    throw InputError(name + ".cx/cy", text(k.cx_px) + ", " + text(k.cy_px),
                     "a finite principal point (pixels)");
  if (!finite_nonnegative(c.min_range_m))
    throw InputError("--min-range", text(c.min_range_m), "a finite number >= 0 (metres)");
  if (!(std::isfinite(c.max_range_m) && c.max_range_m > c.min_range_m))
    throw InputError("--max-range", text(c.max_range_m),
                     "a finite number > the min range " + text(c.min_range_m) + " (metres)");
  const RigidTransform& T = c.T_body_camera;
  const Quat q = T.rotation;
  const double n =
      std::sqrt(double(q.w) * q.w + double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z);
  if (!pose_usable(T) || !(std::fabs(n - 1.0) <= 1e-3))
    throw InputError(name + ".T_body_camera",
                     "(" + text(q.w) + ", " + text(q.x) + ", " + text(q.y) + ", " + text(q.z) + ")",
                     "a finite translation and a unit quaternion (norm within 1e-3 of 1)");
}

}  // namespace

PinholeIntrinsics pinhole_from_hfov(int32_t width, int32_t height, double hfov_deg) {
  if (width < 1 || width > kMaxImageEdge)
    throw InputError("--width", std::to_string(width),
                     "an integer in [1, " + std::to_string(kMaxImageEdge) + "] (pixels)");
  if (height < 1 || height > kMaxImageEdge)
    throw InputError("--height", std::to_string(height),
                     "an integer in [1, " + std::to_string(kMaxImageEdge) + "] (pixels)");
  if (!(std::isfinite(hfov_deg) && hfov_deg > 0.0 && hfov_deg < 180.0))
    throw InputError("--hfov", text(hfov_deg), "degrees in (0, 180)");
  const double kPi = 3.14159265358979323846;
  const double f = 0.5 * double(width) / std::tan(0.5 * hfov_deg * kPi / 180.0);
  PinholeIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx_px = float(f);
  k.fy_px = float(f);
  k.cx_px = 0.5f * float(width);
  k.cy_px = 0.5f * float(height);
  if (!(std::isfinite(k.fx_px) && k.fx_px > 0.0f))  // hfov within a hair of 0 or 180
    throw InputError("--hfov", text(hfov_deg), "degrees in (0, 180) giving a finite focal length");
  return k;
}

DepthRenderConfig single_camera_config(const PinholeIntrinsics& intrinsics, float min_range_m,
                                       float max_range_m) {
  DepthRenderConfig c;
  DepthCamera cam;
  cam.intrinsics = intrinsics;
  cam.min_range_m = min_range_m;
  cam.max_range_m = max_range_m;
  c.cameras.push_back(cam);
  return c;
}

void validate_depth_config(const DepthRenderConfig& config) {
  const int64_t n = int64_t(config.cameras.size());
  if (n < 1 || n > kMaxCamerasPerRig)
    throw InputError("cameras", std::to_string(n),
                     "1.." + std::to_string(kMaxCamerasPerRig) + " cameras per env");
  for (int64_t i = 0; i < n; ++i) {
    const DepthCamera& c = config.cameras[size_t(i)];
    validate_camera(c, "cameras[" + std::to_string(i) + "]");
    if (c.intrinsics.width != config.cameras[0].intrinsics.width ||
        c.intrinsics.height != config.cameras[0].intrinsics.height)
      throw InputError(
          "cameras[" + std::to_string(i) + "]",
          std::to_string(c.intrinsics.width) + "x" + std::to_string(c.intrinsics.height),
          "the image size of camera 0 (one (H, W) per rig)");
  }
  if (config.measure != DepthMeasure::kAlongAxis && config.measure != DepthMeasure::kAlongRay)
    throw InputError("measure", std::to_string(int(config.measure)), "along axis or along ray");
  const DepthNoiseParams& z = config.noise;
  if (!finite_nonnegative(z.sigma_at_zero_m))
    throw InputError("--noise-sigma", text(z.sigma_at_zero_m), "a finite number >= 0 (metres)");
  if (!finite_nonnegative(z.sigma_growth_per_m))
    throw InputError("--noise-growth", text(z.sigma_growth_per_m),
                     "a finite number >= 0 (per metre)");
  if (!(z.dropout_probability >= 0.0f && z.dropout_probability <= 1.0f))
    throw InputError("--dropout", text(z.dropout_probability), "a probability in [0, 1]");
  if (!finite_nonnegative(z.quantisation_step_m))
    throw InputError("--quantisation", text(z.quantisation_step_m),
                     "a finite number >= 0 (metres; 0 = off)");
  if (!(std::isfinite(config.hit_threshold_voxels) && config.hit_threshold_voxels > 0.0f &&
        config.hit_threshold_voxels <= 0.5f))
    throw InputError("hit_threshold_voxels", text(config.hit_threshold_voxels), "(0, 0.5] voxels");
  if (!(std::isfinite(config.probe_voxels) && config.probe_voxels > 0.0f &&
        config.probe_voxels <= 1.0f))
    throw InputError("probe_voxels", text(config.probe_voxels), "(0, 1] voxels");
  if (config.max_steps < 1 || config.max_steps > 4096)
    throw InputError("max_steps", std::to_string(config.max_steps), "1..4096");
  if (config.refine_steps < 0 || config.refine_steps > 32)
    throw InputError("refine_steps", std::to_string(config.refine_steps), "0..32");
  if (config.lane_steps < 1 || config.lane_steps > 64)
    throw InputError("lane_steps", std::to_string(config.lane_steps), "1..64");
  if (config.lane_refill_at < 1 || config.lane_refill_at > 32)
    throw InputError("lane_refill_at", std::to_string(config.lane_refill_at), "1..32");
  if (!(config.tile_width >= 1 && config.tile_width <= 32 &&
        (config.tile_width & (config.tile_width - 1)) == 0))
    throw InputError("tile_width", std::to_string(config.tile_width), "1, 2, 4, 8, 16 or 32");
  if (!(config.blocks_per_sm == 0 || (config.blocks_per_sm >= 8 && config.blocks_per_sm <= 10)))
    throw InputError("blocks_per_sm", std::to_string(config.blocks_per_sm), "0, 8, 9 or 10");
  if (!(std::isfinite(config.bound_switch_voxels) && config.bound_switch_voxels > 0.0f &&
        config.bound_switch_voxels <= 64.0f))
    throw InputError("bound_switch_voxels", text(config.bound_switch_voxels), "(0, 64] voxels");
}

DepthRenderParams depth_render_params(const DepthRenderConfig& config, float resolution_m,
                                      uint64_t first_env_index, uint32_t frame) {
  validate_depth_config(config);
  if (!(std::isfinite(resolution_m) && resolution_m > 0.0f))
    throw InputError("resolution", text(resolution_m), "a finite number > 0 (metres)");
  DepthRenderParams p;
  p.cameras = int32_t(config.cameras.size());
  p.width = config.cameras[0].intrinsics.width;
  p.height = config.cameras[0].intrinsics.height;
  for (int32_t i = 0; i < p.cameras; ++i) p.camera[i] = config.cameras[size_t(i)];
  p.measure = config.measure;
  p.noise = config.noise;
  p.trace.inv_lipschitz = kInvSqrt3;
  p.trace.hit_threshold_m = config.hit_threshold_voxels * resolution_m;
  p.trace.probe_m = config.probe_voxels * resolution_m;
  p.trace.max_steps = config.max_steps;
  p.trace.refine_steps = config.refine_steps;
  p.solve_surface_cells = config.solve_surface_cells;
  p.trace.bound_switch_m = config.bound_switch_voxels * resolution_m;
  p.per_ray_lipschitz = config.per_ray_lipschitz;
  p.cell_memo = config.cell_memo;
  p.cell_slope = config.cell_slope;
  p.tile_width = config.tile_width;
  p.blocks_per_sm = config.blocks_per_sm;
  p.first_env_index = first_env_index;
  p.frame = frame;
  return p;
}

void render_depth(Backend backend, const EsdfBatchView& field, const float* poses_world_body,
                  const DepthRenderConfig& config, uint64_t first_env_index, uint32_t frame,
                  const DepthOutputs& out, DepthKernel kernel, const CellBoundBatchView& bound,
                  const CornerQuadBatchView& quads) {
  DepthRenderParams params =
      depth_render_params(config, field.resolution_m, first_env_index, frame);
  if (bound.code && !(bound.quantum_m > 0.0f))
    throw std::invalid_argument("render_depth: cell bounds with a quantum <= 0");
  if (config.cell_slope && (bound.code || quads.quads))
    throw InputError("cell_slope", "true",
                     "the exact field only (not with cell bounds or corner quads)");
  params.bound = bound;
  params.quads = quads;
  if (field.n_envs <= 0) return;
  if (!out.depth_m || !poses_world_body || !field.distance_m)
    throw std::invalid_argument("render_depth: null field, poses or depth output");
  if ((kernel == DepthKernel::kTiled || kernel == DepthKernel::kChunked ||
       kernel == DepthKernel::kLanes) &&
      backend != Backend::kCuda)
    throw std::invalid_argument(
        "render_depth: the tiled, chunked and lanes kernels need the cuda backend");
  const bool tiled = backend == Backend::kCuda && kernel != DepthKernel::kPortable;
#if AEROBATCH_WITH_CUDA
  if (tiled) {
    detail::render_depth_tiled_cuda(field, poses_world_body, params, out,
                                    kernel == DepthKernel::kAuto ? DepthKernel::kTiled : kernel,
                                    config.lane_steps, config.lane_refill_at);
    detail::backend_synchronize(backend);
    return;
  }
#else
  (void)tiled;
#endif
  const int64_t rays = field.n_envs * params.cameras * int64_t(params.height) * params.width;
  parallel_for(backend, rays,
               PortableDepthBody{field, grid_centres_low_m(field), grid_centres_high_m(field),
                                 poses_world_body, params, out});
  detail::backend_synchronize(backend);
}

Buffer<float> render_depth(const WorldBatch& batch, const Buffer<float>& poses_world_body,
                           const DepthRenderConfig& config, uint32_t frame) {
  validate_depth_config(config);
  const int64_t n = batch.size();
  if (poses_world_body.backend() != batch.backend() || poses_world_body.size() != n * 7)
    throw std::invalid_argument("render_depth: poses must be (N, 7) floats on the batch's backend");
  const int64_t pixels = int64_t(config.cameras.size()) * config.cameras[0].intrinsics.height *
                         config.cameras[0].intrinsics.width;
  const std::string request = std::to_string(n) + " envs x " + std::to_string(pixels) + " pixels";
  require_memory(batch.backend(),
                 checked_mul(uint64_t(n), uint64_t(pixels) * 4u, "--count", request), "--count",
                 request);
  Buffer<float> depth(batch.backend(), n * pixels);
  DepthOutputs out;
  out.depth_m = depth.data();
  const uint64_t first = n > 0 ? batch.info().front().index : 0;
  render_depth(batch.backend(), batch.view(), poses_world_body.data(), config, first, frame, out);
  return depth;
}

}  // namespace aerobatch
