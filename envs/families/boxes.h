// City-block geometry: streets along the low edges and between blocks; each block holds, with
// probability `fill`, one box-shaped building set back from its block edges, of random height.
#pragma once

#include <cmath>

#include "envs/families/world_spec.h"
#include "kernels/core/philox.h"
#include "kernels/core/sampling.h"

namespace aerobatch {

// The height above the low z corner of world k's building over the ground point (x, y), or -inf
// where none stands there: the point (x, y, z) is occupied exactly when z - low z is below it.
AB_HD_INLINE float boxes_column_top(const WorldSpec& w, uint64_t world, float x, float y) {
  const BoxesParams& b = w.boxes;
  const Vec3 lo = w.low_m();
  const float period = b.block_m + b.street_m;
  const float lx = x - lo.x - b.street_m, ly = y - lo.y - b.street_m;
  if (lx < 0.0f || ly < 0.0f) return -INFINITY;  // the first streets
  const int32_t a = int32_t(floorf(lx / period)), c = int32_t(floorf(ly / period));
  const float fx = lx - float(a) * period, fy = ly - float(c) * period;  // within the cell
  if (fx >= b.block_m || fy >= b.block_m) return -INFINITY;              // a street
  const RandomStream stream{w.seed, kPurposeBoxes};
  // blocks are numbered along a fixed 4096-wide raster, so the numbering ignores the grid size
  const uint32_t block = uint32_t(a) * 4096u + uint32_t(c);
  const Philox4x32Counter r0 = stream.draw4(world, 2 * block);
  if (!(uniform_float(r0.v[0]) < b.fill)) return -INFINITY;
  const Philox4x32Counter r1 = stream.draw4(world, 2 * block + 1);
  const float x0 = uniform_in(0.0f, b.setback_max_m, r0.v[1]);
  const float x1 = b.block_m - uniform_in(0.0f, b.setback_max_m, r0.v[2]);
  const float y0 = uniform_in(0.0f, b.setback_max_m, r0.v[3]);
  const float y1 = b.block_m - uniform_in(0.0f, b.setback_max_m, r1.v[0]);
  const float height = uniform_in(b.height_min_m, b.height_max_m, r1.v[1]);
  return fx >= x0 && fx < x1 && fy >= y0 && fy < y1 ? height : -INFINITY;
}

// The point p under its column's top (boxes_column_top, or a table of it).
AB_HD_INLINE bool boxes_occupied_given_column(const WorldSpec& w, Vec3 p, float column_top) {
  return p.z - w.low_m().z < column_top;
}

AB_HD_INLINE bool boxes_occupied(const WorldSpec& w, uint64_t world, Vec3 p) {
  return boxes_occupied_given_column(w, p, boxes_column_top(w, world, p.x, p.y));
}

}  // namespace aerobatch
