// The CUDA-specialised depth renderer: the same per-pixel function as the portable body
// (render_depth_pixel), so the same floats, with a thread mapping and loads chosen for the GPU.
//
//  * A warp renders an 8 x 4 pixel tile instead of 32 pixels of one row: neighbouring rays of a
//    2-D tile take similar step counts (less divergence) and touch the same voxels (more cache
//    hits), whatever the image width.
//  * Field corners and poses are read through the read-only data cache (__ldg); the corner
//    addressing and every float operation are those of kernels/trace/esdf_field.h, in order.
//  * No 64-bit division per ray: one per tile.
// tests/test_render.cpp (run on a GPU machine) checks it bit for bit against the portable body.
#include <cuda_runtime.h>

#include "envs/sensors/depth_camera.h"
#include "host/cuda_check.h"
#include "host/parallel_for.h"
#include "kernels/trace/esdf_field.h"

namespace aerobatch {

namespace {

constexpr int kTileW = 8, kTileH = 4;  // one warp
constexpr int kWarpsPerBlock = 4;

struct LdgLoad {
  AB_HD_INLINE float operator()(const float* p) const {
#if defined(__CUDA_ARCH__)
    return __ldg(p);
#else
    return *p;
#endif
  }
};

// One warp renders tile `tile` (of all images, in order) of 8 x 4 pixels.
__device__ __forceinline__ void render_tile(const EsdfBatchView& field, const Vec3& box_lo_m,
                                            const Vec3& box_hi_m, const float* __restrict__ poses,
                                            const DepthRenderParams& params,
                                            const DepthOutputs& out, int32_t tiles_x,
                                            int32_t tiles_per_image, int64_t image, int32_t t) {
  const int lane = int(threadIdx.x);
  const int du = lane % kTileW, dv = lane / kTileW;
  const int32_t ty = t / tiles_x, tx = t - ty * tiles_x;
  const int32_t u = tx * kTileW + du, v = ty * kTileH + dv;
  if (u >= params.width || v >= params.height) return;
  const int64_t env = image / params.cameras;
  const int32_t cam = int32_t(image - env * params.cameras);
  const float* q = poses + env * 7;
  const RigidTransform T_world_body = pose_from_floats(
      __ldg(q), __ldg(q + 1), __ldg(q + 2), __ldg(q + 3), __ldg(q + 4), __ldg(q + 5), __ldg(q + 6));
  const DepthPixel px = render_depth_pixel(esdf_env_field<LdgLoad>(field, env), box_lo_m, box_hi_m,
                                           T_world_body, params, env, cam, u, v);
  const int64_t ray = (image * params.height + v) * params.width + u;
  out.depth_m[ray] = px.value_m;
  if (out.status) out.status[ray] = px.status;
  if (out.samples) out.samples[ray] = px.samples;
}

__global__ void __launch_bounds__(32 * kWarpsPerBlock)
    depth_tiled_kernel(EsdfBatchView field, Vec3 box_lo_m, Vec3 box_hi_m,
                       const float* __restrict__ poses, DepthRenderParams params, DepthOutputs out,
                       int32_t tiles_x, int32_t tiles_per_image, int64_t n_tiles) {
  const int64_t stride = int64_t(gridDim.x) * kWarpsPerBlock;
  for (int64_t tile = int64_t(blockIdx.x) * kWarpsPerBlock + threadIdx.y; tile < n_tiles;
       tile += stride) {
    const int64_t image = tile / tiles_per_image;
    render_tile(field, box_lo_m, box_hi_m, poses, params, out, tiles_x, tiles_per_image, image,
                int32_t(tile - image * tiles_per_image));
  }
}

// A block renders a chunk of kChunkTiles consecutive tiles of one image, so that the rays of one
// env meet in one SM's L1 instead of spreading over a few dozen SMs (a 64 x 48 image, 96 tiles,
// is one chunk). Launched with the L1 carveout at its largest: the kernel uses no shared memory.
constexpr int kChunkWarps = 8;
constexpr int kChunkTiles = 96;

__global__ void __launch_bounds__(32 * kChunkWarps)
    depth_chunk_kernel(EsdfBatchView field, Vec3 box_lo_m, Vec3 box_hi_m,
                       const float* __restrict__ poses, DepthRenderParams params, DepthOutputs out,
                       int32_t tiles_x, int32_t tiles_per_image, int32_t chunks_per_image,
                       int64_t n_chunks) {
  for (int64_t chunk = blockIdx.x; chunk < n_chunks; chunk += gridDim.x) {
    const int64_t image = chunk / chunks_per_image;
    const int32_t first = int32_t(chunk - image * chunks_per_image) * kChunkTiles;
    const int32_t end = min(first + kChunkTiles, tiles_per_image);
    for (int32_t t = first + int32_t(threadIdx.y); t < end; t += kChunkWarps)
      render_tile(field, box_lo_m, box_hi_m, poses, params, out, tiles_x, tiles_per_image, image,
                  t);
  }
}

}  // namespace

namespace detail {

void render_depth_tiled_cuda(const EsdfBatchView& field, const float* poses_world_body,
                             const DepthRenderParams& params, const DepthOutputs& out,
                             bool chunked) {
  const int32_t tiles_x = (params.width + kTileW - 1) / kTileW;
  const int32_t tiles_y = (params.height + kTileH - 1) / kTileH;
  const int32_t tiles_per_image = tiles_x * tiles_y;
  const int64_t images = field.n_envs * params.cameras;
  const int64_t n_tiles = images * int64_t(tiles_per_image);
  if (n_tiles <= 0) return;
  // enough blocks to fill the device a few times over; the loops stride over the rest
  const int64_t limit = int64_t(cuda_grid_size_limit()) * 2;
  if (chunked) {
    static const bool carveout_set = [] {
      AEROBATCH_CUDA_CHECK(cudaFuncSetAttribute(depth_chunk_kernel,
                                                cudaFuncAttributePreferredSharedMemoryCarveout, 0));
      return true;
    }();
    (void)carveout_set;
    const int32_t chunks_per_image = (tiles_per_image + kChunkTiles - 1) / kChunkTiles;
    const int64_t n_chunks = images * chunks_per_image;
    const int blocks = int(n_chunks < limit ? n_chunks : limit);
    depth_chunk_kernel<<<blocks, dim3(32, kChunkWarps)>>>(
        field, grid_centres_low_m(field), grid_centres_high_m(field), poses_world_body, params, out,
        tiles_x, tiles_per_image, chunks_per_image, n_chunks);
  } else {
    const int64_t blocks_needed = (n_tiles + kWarpsPerBlock - 1) / kWarpsPerBlock;
    const int blocks = int(blocks_needed < limit ? blocks_needed : limit);
    depth_tiled_kernel<<<blocks, dim3(32, kWarpsPerBlock)>>>(
        field, grid_centres_low_m(field), grid_centres_high_m(field), poses_world_body, params, out,
        tiles_x, tiles_per_image, n_tiles);
  }
  AEROBATCH_CUDA_CHECK_LAUNCH();
}

}  // namespace detail

}  // namespace aerobatch
