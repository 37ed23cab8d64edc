// The CUDA depth kernels' thread mapping, shared by the exact tiled kernels
// (depth_camera_tiled.cu) and the texture fast mode (depth_texture.cu): a warp renders an 8 x 4
// pixel tile; the chunked mapping gives a block kChunkTiles consecutive tiles of one image.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

#include "envs/sensors/depth_camera.h"
#include "envs/sensors/depth_tiles_shape.h"
#include "kernels/render/depth_pixel.h"

namespace aerobatch::depth_tiles {

constexpr int kChunkWarps = 8;
constexpr int kChunkTiles = 96;  // a 64 x 48 image

// One warp renders tile t of image `image` (env * cameras + cam); field_of(env) gives the env's
// field functor.
template <class FieldOf>
__device__ __forceinline__ void render_tile(const FieldOf& field_of, const Vec3& box_lo_m,
                                            const Vec3& box_hi_m, const float* __restrict__ poses,
                                            const DepthRenderParams& params,
                                            const DepthOutputs& out, int32_t tiles_x, int64_t image,
                                            int32_t t) {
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
  const DepthPixel px =
      render_depth_pixel(field_of(env), box_lo_m, box_hi_m, T_world_body, params, env, cam, u, v);
  const int64_t ray = (image * params.height + v) * params.width + u;
  out.depth_m[ray] = px.value_m;
  if (out.status) out.status[ray] = px.status;
  if (out.samples) out.samples[ray] = px.samples;
  if (out.bound_samples) out.bound_samples[ray] = px.bound_samples;
}

// A block per chunk of kChunkTiles consecutive tiles of one image, so that the rays of one env
// meet in one SM's caches; grid-stride over the chunks.
template <class FieldOf>
__device__ __forceinline__ void render_chunks(const FieldOf& field_of, const Vec3& box_lo_m,
                                              const Vec3& box_hi_m, const float* __restrict__ poses,
                                              const DepthRenderParams& params,
                                              const DepthOutputs& out, int32_t tiles_x,
                                              int32_t tiles_per_image, int32_t chunks_per_image,
                                              int64_t n_chunks) {
  for (int64_t chunk = blockIdx.x; chunk < n_chunks; chunk += gridDim.x) {
    const int64_t image = chunk / chunks_per_image;
    const int32_t first = int32_t(chunk - image * chunks_per_image) * kChunkTiles;
    const int32_t end = min(first + kChunkTiles, tiles_per_image);
    for (int32_t t = first + int32_t(threadIdx.y); t < end; t += kChunkWarps)
      render_tile(field_of, box_lo_m, box_hi_m, poses, params, out, tiles_x, image, t);
  }
}

// Tiles and chunks of one launch.
struct TileGrid {
  int32_t tiles_x = 0, tiles_per_image = 0, chunks_per_image = 0;
  int64_t images = 0, n_tiles = 0, n_chunks = 0;
};

inline TileGrid tile_grid(const DepthRenderParams& params, int64_t n_envs) {
  TileGrid g;
  g.tiles_x = (params.width + kTileW - 1) / kTileW;
  const int32_t tiles_y = (params.height + kTileH - 1) / kTileH;
  g.tiles_per_image = g.tiles_x * tiles_y;
  g.chunks_per_image = (g.tiles_per_image + kChunkTiles - 1) / kChunkTiles;
  g.images = n_envs * params.cameras;
  g.n_tiles = g.images * g.tiles_per_image;
  g.n_chunks = g.images * g.chunks_per_image;
  return g;
}

}  // namespace aerobatch::depth_tiles
