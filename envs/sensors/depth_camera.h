// The batched depth camera: every camera of every env rendered in one launch by sphere tracing
// each env's ESDF, into a (n_envs, cameras, height, width) float32 tensor on the field's backend.
//
// Conventions (kernels/render/depth_pixel.h has the full list):
//  * camera frame = body frame axes (x forward, y left, z up); the identity body-to-camera
//    transform looks along body +x with image up along body +z; pixel (u, v) looks through its
//    centre, (1, -(u + 0.5 - cx) / fx, -(v + 0.5 - cy) / fy) in the camera frame;
//  * poses: float32 (n_envs, 7) = x, y, z, qw, qx, qy, qz, body to world (Hamilton quaternions);
//  * values: metres along the optical axis (or along the ray); 0 (kDepthNoReturn) = no valid
//    return: nothing within range inside the grid, camera inside an obstacle, out of
//    [min_range, max_range], dropout, steps exhausted, unusable pose. Never NaN or inf;
//  * the grid is the world: rays end where they leave the box of voxel centres;
//  * trace (kernels/trace/sphere_trace.h): stride = field / sqrt(3), so never past the trilinear
//    interpolant's first zero crossing; the march stops where the field reads below
//    hit_threshold_voxels (1/128 voxel: 3.9 mm at 0.5 m), probes at 2d, 8d and probe_voxels
//    (1/8 voxel) ahead for the sign change, and refine_steps (6) bisections plus a secant step put
//    the hit on the zero crossing (within 1/512 voxel; on analytic scenes errors are ~1e-6 m).
//    No crossing within the probes (grazing, or a near miss within the threshold): the hit stays
//    where the field fell below the threshold. At most max_steps (256) march samples, then
//    kDepthMaxSteps (no return): rays crawling along a surface just outside the threshold,
//    about 1e-4 of the rays of the analytic test scenes, none in the forest benchmark.
#pragma once

#include <cstdint>
#include <vector>

#include "envs/world_batch.h"
#include "host/backend.h"
#include "host/buffer.h"
#include "kernels/esdf/grid.h"
#include "kernels/render/depth_pixel.h"

namespace aerobatch {

// fx = fy = (width / 2) / tan(hfov / 2), cx = width / 2, cy = height / 2 (square pixels). tan is
// taken here, on the host, in double. Throws InputError("--hfov", ...) unless 0 < hfov < 180 and
// InputError("--width" / "--height", ...) for a size outside [1, 16384].
PinholeIntrinsics pinhole_from_hfov(int32_t width, int32_t height, double hfov_deg);

// One camera of the rig: intrinsics, mount (T_body_camera, default identity) and range (default
// [0, 20] m). The kernel's own struct: the host hands it over as is.
using DepthCamera = DepthCameraModel;

struct DepthRenderConfig {
  std::vector<DepthCamera> cameras;  // 1..kMaxCamerasPerRig, all of one width and height
  DepthMeasure measure = DepthMeasure::kAlongAxis;
  DepthNoiseParams noise;  // all zero: off
  // the trace, in voxels of the field (the interpolant's natural scale)
  float hit_threshold_voxels = 1.0f / 128.0f;
  float probe_voxels = 1.0f / 8.0f;
  int32_t max_steps = 256;
  int32_t refine_steps = 6;
  // stride = field / (|dir_x| + |dir_y| + |dir_z|) per ray (sound: each partial derivative of the
  // interpolant is at most 1), instead of field / sqrt(3) for every ray
  bool per_ray_lipschitz = true;
  // with cell bounds (render_depth's `bound`): stride on the bound while it reads at least this,
  // the exact field below it (kernels/trace/cell_bound.h). A cell whose corners are all free
  // reads at least 0.5 voxel (the half-voxel correction) less a quantum, so 1/4 voxel marches on
  // the bounds everywhere but in the cells that touch an obstacle.
  float bound_switch_voxels = 0.25f;
  // with cell bounds: in the cells that touch an obstacle, solve for the ray's first crossing
  // from the cell's corners (kernels/trace/cell_crossing.h) instead of the exact march's
  // threshold, probes and bisections. A hit is then always on the interpolant's zero set; a ray
  // that only comes within the threshold of a surface (the exact march's "threshold hit") passes.
  bool solve_surface_cells = true;
  // the exact march through a one-cell memo (EsdfCellMemoField): a sample in the cell of the one
  // before it reuses its eight corners instead of loading them again. The same values, bit for
  // bit, with about half the corner loads on dense-forest W1 rays; off by default since on an H100
  // the march without it is 8 % faster on W1 and 4 % on W2 (bench/RESULTS.md, session 23).
  bool cell_memo = false;
  // the exact march with the cell-slope stride (kernels/trace/cell_slope.h): each sample also
  // bounds how fast the interpolant can fall along the ray inside its cell, from the cell's corner
  // differences, and the march strides by that bound inside the cell and by the global one past
  // it. The same guarantee with fewer samples; the samples' points differ, so do depths, within
  // the refinement's bracket (bench/RESULTS.md). The CUDA kernels take it without the memo (the
  // memo's form goes through the CPU's field). Not with cell bounds or corner quads.
  bool cell_slope = false;
  // DepthKernel::kLanes: march steps a lane takes between looks for a new ray (1..64). Short
  // rounds follow each ray's own length closely; each round costs a ballot and the field's setup.
  int32_t lane_steps = 2;
  // DepthKernel::kLanes: lanes whose rays have ended take new ones once this many wait (1..32; 1:
  // at once). Rays started together sample together and share cache lines; one at a time, the
  // lockstep is shortest but lines are shared least (bench/RESULTS.md).
  int32_t lane_refill_at = 1;
  // CUDA tiled, chunked and lanes kernels: a warp renders a tile of tile_width x (32 /
  // tile_width) pixels (1, 2, 4, 8, 16 or 32 wide). Only which rays march together changes,
  // never a pixel. 4 x 8: a column of pixels meets an upright obstacle (a trunk, a wall) at about
  // one depth, so a taller tile's rays take more alike step counts; on an H200 W1 renders 1.09x
  // faster than at 8 x 4 and W2 1.04x (bench/RESULTS.md, session 24).
  int32_t tile_width = 4;
  // CUDA tiled kernel on the exact field: 0, compiled as ptxas chooses; 8, 9 or 10, compiled for
  // at least that many resident blocks (of 4 warps) an SM, a budget of 64, 56 or 48 registers a
  // thread. The same pixels; what differs is how ptxas spends registers. Left to itself it took
  // 48 and issued a sample's eight loads two at a time between their arithmetic; at 56 it issues
  // all eight first: on an H100 W1 in 2.344 against 2.662 ms (bench/RESULTS.md, session 24).
  // Not 0: the chunked kernel on the exact field is compiled for 4 blocks of 8 warps (a budget of
  // 64 registers).
  int32_t blocks_per_sm = 9;
};

// A config with one camera of `intrinsics` (identity mount) and the given range.
DepthRenderConfig single_camera_config(const PinholeIntrinsics& intrinsics, float min_range_m,
                                       float max_range_m);

// Throws InputError naming the field ("cameras", "--width", "--max-range", "noise.dropout", ...)
// for a config that cannot be rendered.
void validate_depth_config(const DepthRenderConfig& config);

// The kernel parameters for a field of resolution `resolution_m` (validates the config).
DepthRenderParams depth_render_params(const DepthRenderConfig& config, float resolution_m,
                                      uint64_t first_env_index, uint32_t frame);

// Where the outputs go, on the field's backend. depth_m: (n_envs, cameras, H, W), required;
// status (DepthStatus codes) and samples (field evaluations per ray) of the same shape, optional.
struct DepthOutputs {
  float* depth_m = nullptr;
  uint8_t* status = nullptr;
  uint16_t* samples = nullptr;
  uint16_t* bound_samples = nullptr;  // march steps on the cell bounds, optional
};

enum class DepthKernel {
  kAuto,      // the tiled kernel on CUDA (bitwise equal to the portable body and 1.4x to 1.6x
              // faster on an H200: bench/RESULTS.md), the portable body on the CPU
  kPortable,  // one thread per ray through parallel_for: the reference, on both backends
  kTiled,     // CUDA only: a warp per pixel tile (config.tile_width), read-only-cache loads;
              // bit-identical
  kChunked,   // CUDA only: the tiled warps, a block per 96 tiles of one image (one env's rays
              // share one SM's L1); bit-identical
  kLanes,     // CUDA only: warps whose lanes take the next ray as soon as theirs ends
              // (config.lane_steps march steps a round), so a warp does not wait for its longest
              // ray; bit-identical
};

// Renders every camera of every env of `field` (poses_world_body: (field.n_envs, 7) on
// `backend`) in one launch and waits for it. Env e keys its noise as env first_env_index + e, so
// an env's image depends on its index, never on the batch it is rendered in. With `bound` (the
// field's CellBounds, envs/cell_bound.h) the march strides on the 8-bit cell bounds through cells
// that touch no obstacle and (config.solve_surface_cells) solves for the crossing in those that
// do: the same guarantee with far fewer float reads; depths agree with the exact march's to its
// refinement (not bit for bit), except where the exact march stops at a threshold hit on a
// grazed surface that the solve passes. GPU == CPU bit for bit either way. With `quads` (the
// field's CornerQuads, envs/corner_quads.h) and no `bound`, the exact march reads each sample's
// corners as two 16-byte quads instead of eight floats: the same images bit for bit.
void render_depth(Backend backend, const EsdfBatchView& field, const float* poses_world_body,
                  const DepthRenderConfig& config, uint64_t first_env_index, uint32_t frame,
                  const DepthOutputs& out, DepthKernel kernel = DepthKernel::kAuto,
                  const CellBoundBatchView& bound = {}, const CornerQuadBatchView& quads = {});

// The same for a WorldBatch: allocates the (N, cameras, H, W) tensor on the batch's backend
// (poses on that backend too, N * 7 floats) and keys the noise by each world's index.
Buffer<float> render_depth(const WorldBatch& batch, const Buffer<float>& poses_world_body,
                           const DepthRenderConfig& config, uint32_t frame = 0);

#if AEROBATCH_WITH_CUDA
namespace detail {
// kernel: kTiled, kChunked or kLanes (then lane_steps march steps a round, refills once
// lane_refill_at lanes wait)
void render_depth_tiled_cuda(const EsdfBatchView& field, const float* poses_world_body,
                             const DepthRenderParams& params, const DepthOutputs& out,
                             DepthKernel kernel, int32_t lane_steps, int32_t lane_refill_at);
}  // namespace detail
#endif

}  // namespace aerobatch
