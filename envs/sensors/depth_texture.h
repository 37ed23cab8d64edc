// The fast depth mode (opt-in, CUDA only): the batch's ESDF copied once into one 3-D texture
// atlas (each env a tile), sampled with the texture unit's trilinear filtering instead of eight
// loads and seven lerps per sample. The exact mode (render_depth) stays the default.
//
// What changes against the exact mode, by the hardware's definition of linear filtering (CUDA
// Programming Guide, "Texture Fetching"): the interpolation weights are fixed point with 8
// fractional bits, so a sample reads the interpolant at a point moved by up to 1/256 voxel per
// axis, and kHalf stores the field in IEEE half precision (relative rounding 2^-11). The march,
// hit threshold, probes and refinement are the exact mode's, on that field. Its depth differs
// from the exact mode's by a few millimetres on forest worlds (bench/RESULTS.md has the measured
// distribution), and the exact mode's guarantee (never past the interpolant's first crossing) is
// kept only up to that difference. GPU == CPU does not apply: there is no CPU texture unit, and the
// class exists only in CUDA builds (AEROBATCH_WITH_CUDA).
#pragma once

#include <cstdint>

#include "envs/sensors/depth_camera.h"
#include "kernels/esdf/grid.h"

namespace aerobatch {

enum class DepthFieldPrecision { kFloat, kHalf };

class DepthTextureField {
 public:
  // Copies `field` (on the CUDA backend) into the atlas. Throws InputError("--count", ...) when
  // the envs do not fit in the largest 3-D texture the device allows or the atlas and its
  // staging copy do not fit in device memory, std::runtime_error on a CUDA error.
  DepthTextureField(const EsdfBatchView& field, DepthFieldPrecision precision);
  ~DepthTextureField();
  DepthTextureField(const DepthTextureField&) = delete;
  DepthTextureField& operator=(const DepthTextureField&) = delete;

  const EsdfBatchView& field() const { return field_; }
  DepthFieldPrecision precision() const { return precision_; }
  int64_t bytes() const { return bytes_; }  // device memory of the atlas
  int32_t tiles_x() const { return tiles_x_; }
  int32_t tiles_y() const { return tiles_y_; }
  uint64_t texture() const { return texture_; }  // cudaTextureObject_t

 private:
  EsdfBatchView field_;
  DepthFieldPrecision precision_;
  int32_t tiles_x_ = 1, tiles_y_ = 1;
  int64_t bytes_ = 0;
  uint64_t texture_ = 0;
  void* array_ = nullptr;  // cudaArray_t
};

// render_depth's fast counterpart: every camera of every env of the atlas in one launch (the
// chunked kernel's mapping), into `out` on the device. poses_world_body: (n_envs, 7) on the device.
void render_depth_fast(const DepthTextureField& atlas, const float* poses_world_body,
                       const DepthRenderConfig& config, uint64_t first_env_index, uint32_t frame,
                       const DepthOutputs& out);

}  // namespace aerobatch
