// The CUDA depth kernels' thread mapping, shared by the exact tiled kernels
// (depth_camera_tiled.cu) and the texture fast mode (depth_texture.cu): a warp renders a pixel
// tile (params.tile_width wide, 32 pixels); the chunked mapping gives a block kChunkTiles
// consecutive tiles of one image; the lanes mapping lets each lane take the next ray as soon as its
// own ends.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

#include "envs/sensors/depth_camera.h"
#include "kernels/render/depth_pixel.h"

namespace aerobatch::depth_tiles {

constexpr int kChunkWarps = 8;
constexpr int kChunkTiles = 96;  // a 64 x 48 image

__device__ __forceinline__ RigidTransform load_pose(const float* __restrict__ poses, int64_t env) {
  const float* q = poses + env * 7;
  return pose_from_floats(__ldg(q), __ldg(q + 1), __ldg(q + 2), __ldg(q + 3), __ldg(q + 4),
                          __ldg(q + 5), __ldg(q + 6));
}

__device__ __forceinline__ void store_pixel(const DepthRenderParams& params,
                                            const DepthOutputs& out, int64_t image, int32_t u,
                                            int32_t v, const DepthPixel& px) {
  const int64_t ray = (image * params.height + v) * params.width + u;
  out.depth_m[ray] = px.value_m;
  if (out.status) out.status[ray] = px.status;
  if (out.samples) out.samples[ray] = px.samples;
  if (out.bound_samples) out.bound_samples[ray] = px.bound_samples;
}

// Tiles and chunks of one launch. A tile is tile_w x tile_h pixels (params.tile_width wide), lane
// l rendering pixel (l % tile_w, l / tile_w) of it.
struct TileGrid {
  int32_t tile_w = 0, tile_h = 0, tile_shift = 0;  // tile_w = 1 << tile_shift
  int32_t tiles_x = 0, tiles_per_image = 0, chunks_per_image = 0;
  int64_t images = 0, n_tiles = 0, n_chunks = 0;
  __host__ __device__ __forceinline__ int32_t lane_u(int lane) const { return lane & (tile_w - 1); }
  __host__ __device__ __forceinline__ int32_t lane_v(int lane) const { return lane >> tile_shift; }
};

inline TileGrid tile_grid(const DepthRenderParams& params, int64_t n_envs) {
  TileGrid g;
  g.tile_w = params.tile_width;
  g.tile_h = 32 / g.tile_w;
  g.tile_shift = 0;
  while ((1 << g.tile_shift) < g.tile_w) ++g.tile_shift;
  g.tiles_x = (params.width + g.tile_w - 1) / g.tile_w;
  const int32_t tiles_y = (params.height + g.tile_h - 1) / g.tile_h;
  g.tiles_per_image = g.tiles_x * tiles_y;
  g.chunks_per_image = (g.tiles_per_image + kChunkTiles - 1) / kChunkTiles;
  g.images = n_envs * params.cameras;
  g.n_tiles = g.images * g.tiles_per_image;
  g.n_chunks = g.images * g.chunks_per_image;
  return g;
}

// One warp renders tile t of image `image` (env * cameras + cam); field_of(env) gives the env's
// field functor.
template <class FieldOf>
__device__ __forceinline__ void render_tile(const FieldOf& field_of, const Vec3& box_lo_m,
                                            const Vec3& box_hi_m, const float* __restrict__ poses,
                                            const DepthRenderParams& params,
                                            const DepthOutputs& out, const TileGrid& g,
                                            int64_t image, int32_t t) {
  const int lane = int(threadIdx.x);
  const int32_t ty = t / g.tiles_x, tx = t - ty * g.tiles_x;
  const int32_t u = tx * g.tile_w + g.lane_u(lane), v = ty * g.tile_h + g.lane_v(lane);
  if (u >= params.width || v >= params.height) return;
  const int64_t env = image / params.cameras;
  const int32_t cam = int32_t(image - env * params.cameras);
  const RigidTransform T_world_body = load_pose(poses, env);
  const DepthPixel px =
      render_depth_pixel(field_of(env), box_lo_m, box_hi_m, T_world_body, params, env, cam, u, v);
  store_pixel(params, out, image, u, v, px);
}

// A block per chunk of kChunkTiles consecutive tiles of one image, so that the rays of one env
// meet in one SM's caches; grid-stride over the chunks.
template <class FieldOf>
__device__ __forceinline__ void render_chunks(const FieldOf& field_of, const Vec3& box_lo_m,
                                              const Vec3& box_hi_m, const float* __restrict__ poses,
                                              const DepthRenderParams& params,
                                              const DepthOutputs& out, const TileGrid& g) {
  for (int64_t chunk = blockIdx.x; chunk < g.n_chunks; chunk += gridDim.x) {
    const int64_t image = chunk / g.chunks_per_image;
    const int32_t first = int32_t(chunk - image * g.chunks_per_image) * kChunkTiles;
    const int32_t end = min(first + kChunkTiles, g.tiles_per_image);
    for (int32_t t = first + int32_t(threadIdx.y); t < end; t += kChunkWarps)
      render_tile(field_of, box_lo_m, box_hi_m, poses, params, out, g, image, t);
  }
}

// Lanes that refill. A tile's rays take different numbers of march steps (on the W1 forest
// images its longest ray 1.76x the mean, bench/RESULTS.md) and a warp of one tile waits for the
// longest. Here each lane holds one ray (DepthRay), advances it `steps` march steps a round, and
// takes the next ray once its own has ended and `refill_at` lanes wait (1: at once): a warp pays
// about the mean plus a round's overhead.
// Rays are numbered tile by tile (32 a tile, in the tiled kernel's lane order, tiles of an image
// in order, images in order). A warp takes them from a chunk of kLaneChunkTiles consecutive tiles
// of its own, and the next chunk from the global counter `next` when that one runs out: so a
// warp's lanes hold neighbouring rays, whose loads share cache lines as a tile's do. (Taking
// every ray from the global counter would give a warp's lanes rays of a dozen images at once,
// each load a line of its own: about 3x the tiled kernel's lines a ray.) The field's one-cell
// memo state (memo_state) stays with the lane from round to round and ray to ray. Every pixel is
// render_depth_pixel's, bit for bit.
constexpr int64_t kLaneChunkTiles = 4;

template <class FieldOf>
__device__ __forceinline__ void render_lanes(const FieldOf& field_of, const Vec3& box_lo_m,
                                             const Vec3& box_hi_m, const float* __restrict__ poses,
                                             const DepthRenderParams& params,
                                             const DepthOutputs& out, const TileGrid& g,
                                             unsigned long long* next, int32_t steps,
                                             int32_t refill_at) {
  constexpr unsigned kAll = 0xFFFFFFFFu;
  const unsigned lane = threadIdx.x;
  const int64_t n = g.n_tiles * 32;
  int64_t i = -1;            // the lane's ray; -1: wants one; n: none left
  int64_t pos = 0, end = 0;  // the warp's chunk: its rays not yet taken (the same on every lane)
  int64_t image = 0, env = 0;
  int32_t cam = 0, u = 0, v = 0;
  bool in_image = false;
  DepthRay r;
  CellMemo memo;
  for (;;) {
    const unsigned want = __ballot_sync(kAll, i < 0);
    // refill once refill_at lanes wait (or no lane works): rays started together march together
    // and share cache lines, rays started one by one do not (bench/RESULTS.md)
    // (want is the same on every lane, so the second ballot is taken by all or none)
    if (want && (__popc(int(want)) >= refill_at || !__ballot_sync(kAll, i >= 0 && i < n))) {
      // the lanes that want a ray take the next ones of the warp's chunk [pos, end), in lane
      // order; where it has too few, the rest come from a new chunk (one atomic for the warp)
      const int64_t wanted = __popc(int(want)), rank = __popc(int(want & ((1u << lane) - 1u)));
      const int64_t left = end - pos;
      int64_t take = pos + rank;
      if (left < wanted) {
        unsigned long long base = 0;
        if (lane == 0) base = atomicAdd(next, (unsigned long long)(kLaneChunkTiles * 32));
        const int64_t fresh = int64_t(__shfl_sync(kAll, base, 0));
        if (rank >= left) take = fresh + (rank - left);
        pos = fresh + (wanted - left);
        end = fresh + kLaneChunkTiles * 32;
      } else {
        pos += wanted;
      }
      if (i < 0) {
        i = take < n ? take : n;
        if (i < n) {
          const int64_t tile = i >> 5;
          image = tile / g.tiles_per_image;
          const int32_t t = int32_t(tile - image * g.tiles_per_image);
          const int32_t ty = t / g.tiles_x, tx = t - ty * g.tiles_x;
          const int l = int(i & 31);
          u = tx * g.tile_w + g.lane_u(l);
          v = ty * g.tile_h + g.lane_v(l);
          env = image / params.cameras;
          cam = int32_t(image - env * params.cameras);
          in_image = u < params.width && v < params.height;
          if (in_image) {
            r = depth_ray_begin(box_lo_m, box_hi_m, load_pose(poses, env), params, cam, u, v);
          } else {
            r = DepthRay();
            r.done = true;
          }
        }
      }
    }
    if (!__any_sync(kAll, i < n)) return;  // a lane still waiting (i < 0) gets a ray or n
    if (!(i >= 0 && i < n)) continue;
    if (!r.done) {
      auto field = field_of(env);
      CellMemo* m = memo_state(field);
      if (m) *m = memo;
      depth_ray_advance(r, field, params, steps);
      if (m) memo = *m;
    }
    if (r.done) {
      if (in_image)
        store_pixel(params, out, image, u, v, depth_ray_pixel(r, params, env, cam, u, v));
      i = -1;
    }
  }
}

}  // namespace aerobatch::depth_tiles
