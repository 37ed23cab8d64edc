// The corner quads of a batch's ESDF (kernels/trace/esdf_corner_quads.h), built on the field's
// backend in one pass: 16 bytes a voxel, from which the exact march reads a sample's eight corners
// in two loads. Opt-in (render_depth's `quads`, EdgeCheckParams::quads): 4x the field's memory for
// fewer L1 requests, the same images and edge verdicts bit for bit.
#pragma once

#include "host/backend.h"
#include "host/buffer.h"
#include "kernels/esdf/grid.h"
#include "kernels/trace/esdf_corner_quads.h"

namespace aerobatch {

class CornerQuads {
 public:
  // A quad per voxel of `field` (on `backend`). Throws InputError("--count", ...) when they do not
  // fit in memory.
  CornerQuads(Backend backend, const EsdfBatchView& field);

  CornerQuadBatchView view() const { return {quads_.data()}; }
  const Buffer<CornerQuad>& quads() const { return quads_; }

 private:
  Buffer<CornerQuad> quads_;
};

}  // namespace aerobatch
