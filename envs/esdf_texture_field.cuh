// One env's tile of an ESDF texture atlas (envs/esdf_texture.h) as a field functor, and how far
// a fetch may read from the exact interpolant (kernels/trace/esdf_field.h). CUDA device code.
#pragma once

#include <cuda_runtime.h>

#include <cmath>
#include <cstdint>

#include "envs/esdf_texture.h"
#include "kernels/core/host_device.h"
#include "kernels/trace/esdf_field.h"

namespace aerobatch {

namespace esdf_texture_detail {

__device__ __forceinline__ float clamp_to_centres(float g, int32_t n) {
  g = g > 0.0f ? g : 0.0f;  // also maps NaN to 0
  return g < float(n - 1) ? g : float(n - 1);
}

}  // namespace esdf_texture_detail

// The voxel coordinate as the exact field computes it, clamped to the box of voxel centres as the
// exact field clamps (so the filter's weight on a neighbouring tile's texel is exactly zero), then
// one filtered fetch (texel centres sit at integer + 0.5).
struct TextureEnvField {
  cudaTextureObject_t tex;
  float offset_x, offset_y;  // the tile's first texel + 0.5
  GridShape shape;
  Vec3 origin_m;
  float resolution_m, inv_resolution;
  bool resolution_pow2;

  __device__ __forceinline__ float coord(float p, float o, int32_t n) const {
    return esdf_texture_detail::clamp_to_centres(
        resolution_pow2 ? (p - o) * inv_resolution : (p - o) / resolution_m, n);
  }
  __device__ __forceinline__ float operator()(Vec3 p) const {
    const float gx = coord(p.x, origin_m.x, shape.nx) + offset_x;
    const float gy = coord(p.y, origin_m.y, shape.ny) + offset_y;
    const float gz = coord(p.z, origin_m.z, shape.nz) + 0.5f;
    return tex3D<float>(tex, gx, gy, gz);
  }
};

// Env e's TextureEnvField, for kernels that take a field per env.
struct TextureFieldOf {
  cudaTextureObject_t tex;
  int32_t tiles_x;
  GridShape shape;
  Vec3 origin_m;
  float resolution_m, inv_resolution;
  bool resolution_pow2;

  __device__ __forceinline__ TextureEnvField operator()(int64_t env) const {
    const int32_t tx = int32_t(env % tiles_x), ty = int32_t(env / tiles_x);
    return TextureEnvField{tex,
                           float(tx * shape.nx) + 0.5f,
                           float(ty * shape.ny) + 0.5f,
                           shape,
                           origin_m,
                           resolution_m,
                           inv_resolution,
                           resolution_pow2};
  }
};

inline TextureFieldOf texture_field_of(const EsdfBatchView& field, const EsdfTextureView& t) {
  const bool pow2 = esdf_field_detail::is_power_of_two(field.resolution_m);
  return TextureFieldOf{cudaTextureObject_t(t.texture),
                        t.tiles_x,
                        field.shape,
                        field.origin_m,
                        field.resolution_m,
                        pow2 ? 1.0f / field.resolution_m : 0.0f,
                        pow2};
}

}  // namespace aerobatch
