// The 8-bit cell bounds of a batch's ESDF (kernels/trace/cell_bound.h), built on the field's
// backend in one pass: what the bounded march of the depth renderer reads far from surfaces.
#pragma once

#include <cstdint>

#include "host/backend.h"
#include "host/buffer.h"
#include "kernels/esdf/grid.h"
#include "kernels/trace/cell_bound.h"

namespace aerobatch {

class CellBounds {
 public:
  // One byte per voxel of `field` (on `backend`), cell (i, j, k) at voxel (i, j, k)'s index.
  // Throws InputError("bound_quantum_voxels", ...) unless 0 < quantum_voxels <= 1, and
  // InputError("--count", ...) when the codes do not fit in memory.
  CellBounds(Backend backend, const EsdfBatchView& field, float quantum_voxels);

  CellBoundBatchView view() const { return {code_.data(), quantum_m_}; }
  const Buffer<uint8_t>& codes() const { return code_; }
  float quantum_m() const { return quantum_m_; }

 private:
  Buffer<uint8_t> code_;
  float quantum_m_ = 0.0f;
};

}  // namespace aerobatch
