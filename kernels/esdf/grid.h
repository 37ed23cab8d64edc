// Grid shape and the read-only view of a batch of signed distance fields that kernels sample.
//
// Layout: one float32 tensor (n_envs, nz, ny, nx), C order, 64-bit offsets. Voxel (i, j, k) of
// every env has its centre at origin_m + resolution_m * (i, j, k).
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/core/vec3.h"

namespace aerobatch {

// A voxel of a batch: its env and its (i, j, k) there.
struct BatchVoxel {
  int64_t env;
  int32_t i, j, k;
};

struct GridShape {
  int32_t nx = 0, ny = 0, nz = 0;

  AB_HD_INLINE int64_t voxels() const { return int64_t(nx) * ny * nz; }
  // For (i, j, k) inside the grid. k * ny + j is below nz * ny <= 4096^2 (kMaxGridEdge,
  // envs/esdf.h), so it is formed in 32 bits, and as every term is non-negative the rest is one
  // unsigned wide multiply-add (a signed one costs a 64-bit chain): the same index
  AB_HD_INLINE int64_t index(int32_t i, int32_t j, int32_t k) const {
    return int64_t(uint64_t(uint32_t(k * ny + j)) * uint32_t(nx) + uint32_t(i));
  }
  // The voxel at flat index v of a batch of (n_envs, nz, ny, nx): env * voxels() + index()'s
  // inverse.
  AB_HD_INLINE BatchVoxel batch_voxel(int64_t v) const {
    const int64_t plane = int64_t(nx) * ny;
    BatchVoxel b;
    b.env = v / voxels();
    const int64_t in_env = v - b.env * voxels();
    b.k = int32_t(in_env / plane);
    const int64_t rest = in_env - b.k * plane;
    b.j = int32_t(rest / nx);
    b.i = int32_t(rest - int64_t(b.j) * nx);
    return b;
  }
  // Strictly greater than any squared centre-to-centre distance inside the grid, in voxels^2:
  // the finite stand-in for "no seed" in the transform, and the base of the documented cap.
  AB_HD_INLINE int32_t no_seed_squared() const { return nx * nx + ny * ny + nz * nz; }
};

// The largest magnitude a field value takes: what a voxel reads when its world has no obstacle
// (or no free voxel) at all. Finite, so no inf or NaN ever enters a result.
AB_HD_INLINE float esdf_cap_m(GridShape s, float resolution_m) {
  return sqrtf(float(s.no_seed_squared())) * resolution_m;
}

struct EsdfBatchView {
  const float* distance_m = nullptr;  // (n_envs, nz, ny, nx), signed metres, + free / - inside
  int64_t n_envs = 0;
  GridShape shape;
  float resolution_m = 0.0f;
  Vec3 origin_m;  // centre of voxel (0, 0, 0), shared by the batch

  AB_HD_INLINE const float* env(int64_t e) const { return distance_m + e * shape.voxels(); }
};

}  // namespace aerobatch
