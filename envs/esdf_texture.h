// A batch's ESDF copied once into one 3-D texture atlas (each env a tile), for kernels that sample
// it with the texture unit's trilinear filtering: one fetch a sample instead of eight loads and
// seven lerps. Read by the fast depth mode (envs/sensors/depth_texture.h) and the fast edge checks
// (planners/edge_check.h, EdgeCheckParams::texture); the exact field stays the default of both.
//
// What a fetch reads, by the hardware's definition of linear filtering (CUDA Programming Guide,
// "Texture Fetching"): the interpolation weights are fixed point with 8 fractional bits, so a
// sample reads the interpolant at a point moved by up to 1/256 voxel per axis, and kHalf stores
// the field in IEEE half precision (round to nearest, relative error 2^-11). Since neighbouring
// voxels of an ESDF differ by at most one resolution, the fetch is within
// texture_error_bound_m() of the exact interpolant. The class is defined in CUDA builds only
// (AEROBATCH_WITH_CUDA): there is no CPU texture unit.
#pragma once

#include <cmath>
#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/core/vec3.h"
#include "kernels/esdf/grid.h"

namespace aerobatch {

enum class TexturePrecision : int32_t { kFloat, kHalf };

// What a kernel needs of an atlas; texture 0: none.
struct EsdfTextureView {
  uint64_t texture = 0;  // cudaTextureObject_t
  int32_t tiles_x = 1;
  TexturePrecision precision = TexturePrecision::kFloat;
};

// A bound on |fetch - d~(p)| for a fetch that read `value_m`, d~ the exact interpolant of an ESDF
// (neighbouring voxels differ by at most one resolution r, the hardware's rule as in
// envs/esdf_texture.h), with a factor of two of room on each term:
//   * the weights' 8 fractional bits move the point by up to 2^-8 voxel per axis, along which
//     the interpolant changes by at most r a voxel: 3 r 2^-8, taken as 3 r 2^-7;
//   * kHalf's rounding of each corner, at most 2^-11 of the largest corner, which is within 3 r of
//     d~(p) (one voxel per axis): 2^-10 (|value| + 3 r + the first term), and 2^-18 of the same for
//     the filter's own float arithmetic with kFloat.
// tests/test_plan_edges_texture.cpp measures the largest |fetch - d~| against it.
AB_HD_INLINE float texture_error_bound_m(float value_m, float resolution_m,
                                         TexturePrecision precision) {
  const float weights = 3.0f * resolution_m * 0x1p-7f;
  const float relative = precision == TexturePrecision::kHalf ? 0x1p-10f : 0x1p-18f;
  return weights + relative * (fabsf(value_m) + 3.0f * resolution_m + 2.0f * weights);
}

class EsdfTexture {
 public:
  // Copies `field` (on the CUDA backend) into the atlas. Throws InputError("--count", ...) when
  // the envs do not fit in the largest 3-D texture the device allows or the atlas and its
  // staging copy do not fit in device memory, std::runtime_error on a CUDA error.
  EsdfTexture(const EsdfBatchView& field, TexturePrecision precision);
  ~EsdfTexture();
  EsdfTexture(const EsdfTexture&) = delete;
  EsdfTexture& operator=(const EsdfTexture&) = delete;

  const EsdfBatchView& field() const { return field_; }
  EsdfTextureView view() const { return {texture_, tiles_x_, precision_}; }
  TexturePrecision precision() const { return precision_; }
  int64_t bytes() const { return bytes_; }  // device memory of the atlas
  int32_t tiles_x() const { return tiles_x_; }
  int32_t tiles_y() const { return tiles_y_; }
  uint64_t texture() const { return texture_; }

  // out[i] = env[i]'s fetch at points[i], all on the CUDA device (the points and envs as an edge
  // batch's endpoints: planners/edge_check.h). For tests and for field queries on the atlas.
  void fetch(const Vec3* points, const int32_t* env, int64_t n, float* out) const;

 private:
  EsdfBatchView field_;
  TexturePrecision precision_;
  int32_t tiles_x_ = 1, tiles_y_ = 1;
  int64_t bytes_ = 0;
  uint64_t texture_ = 0;
  void* array_ = nullptr;  // cudaArray_t
};

}  // namespace aerobatch
