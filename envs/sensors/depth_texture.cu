// The fast depth mode (envs/sensors/depth_texture.h): the chunked kernel's mapping on the
// texture atlas's fields.
#include "envs/sensors/depth_texture.h"

#include <cuda_runtime.h>

#include <stdexcept>

#include "envs/esdf_texture_field.cuh"
#include "envs/sensors/depth_tiles.cuh"
#include "host/cuda_check.h"
#include "host/parallel_for.h"

namespace aerobatch {

namespace {

using namespace depth_tiles;

__global__ void __launch_bounds__(32 * kChunkWarps)
    depth_texture_kernel(TextureFieldOf field_of, Vec3 box_lo_m, Vec3 box_hi_m,
                         const float* __restrict__ poses, DepthRenderParams params,
                         DepthOutputs out, TileGrid g) {
  render_chunks(field_of, box_lo_m, box_hi_m, poses, params, out, g);
}

}  // namespace

void render_depth_fast(const EsdfTexture& atlas, const float* poses_world_body,
                       const DepthRenderConfig& config, uint64_t first_env_index, uint32_t frame,
                       const DepthOutputs& out) {
  const EsdfBatchView& field = atlas.field();
  const DepthRenderParams params =
      depth_render_params(config, field.resolution_m, first_env_index, frame);
  if (field.n_envs <= 0) return;
  if (!out.depth_m || !poses_world_body)
    throw std::invalid_argument("render_depth_fast: null poses or depth output");
  const TileGrid g = tile_grid(params, field.n_envs);
  const TextureFieldOf field_of = texture_field_of(field, atlas.view());
  const int64_t limit = int64_t(detail::cuda_grid_size_limit()) * 2;
  const int blocks = int(g.n_chunks < limit ? g.n_chunks : limit);
  depth_texture_kernel<<<blocks, dim3(32, kChunkWarps)>>>(field_of, grid_centres_low_m(field),
                                                          grid_centres_high_m(field),
                                                          poses_world_body, params, out, g);
  AEROBATCH_CUDA_CHECK_LAUNCH();
  AEROBATCH_CUDA_CHECK(cudaDeviceSynchronize());
}

}  // namespace aerobatch
