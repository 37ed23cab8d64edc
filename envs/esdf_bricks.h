// The bricks of a batch's ESDF (kernels/trace/esdf_brick_field.h), built on the field's backend in
// one pass: the same floats, each 2 x 2 x 2 block of voxels in one 32-byte sector and each 4 x 4 x
// 2 block in one 128-byte line, from which the exact march reads a cell's corners in fewer lines.
// Opt-in (EdgeCheckParams::bricks): the field's memory again, the same edge results bit for bit,
// 1.13x to 1.16x faster on an H100 (bench/RESULTS.md, session 30).
#pragma once

#include "host/backend.h"
#include "host/buffer.h"
#include "kernels/esdf/grid.h"
#include "kernels/trace/esdf_brick_field.h"

namespace aerobatch {

class EsdfBricks {
 public:
  // The bricks of `field` (on `backend`). Throws InputError("--count", ...) when they do not fit
  // in memory, InputError("grid", ...) for an env of 2^32 floats or more once padded.
  EsdfBricks(Backend backend, const EsdfBatchView& field);

  EsdfBrickBatchView view() const { return {bricks_.data(), layout_}; }
  const Buffer<float>& floats() const { return bricks_; }

 private:
  BrickLayout layout_;
  Buffer<float> bricks_;
};

}  // namespace aerobatch
