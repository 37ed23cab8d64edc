// Forest geometry: is a point inside one of world k's cylinders? Only the few cells whose
// cylinder could reach the point are generated, so a voxel is evaluated on its own.
#pragma once

#include <cmath>

#include "envs/families/world_spec.h"
#include "kernels/core/philox.h"
#include "kernels/core/sampling.h"

namespace aerobatch {

struct Cylinder {
  float x_m, y_m, radius_m;
};

// Number of cell centres along an axis: first, first + spacing, ... up to high - margin.
AB_HD_INLINE int32_t forest_cells(float first_m, float high_m, const ForestParams& f) {
  const float span = high_m - f.margin_m - first_m;
  return span < 0.0f ? 0 : int32_t(floorf(span / f.spacing_m)) + 1;
}

// Cell (a, b) of world k: centre jitter x, jitter y, then radius, from one Philox block.
AB_HD_INLINE Cylinder forest_cylinder(const WorldSpec& w, uint64_t world, int32_t a, int32_t b,
                                      int32_t cells_y) {
  const RandomStream stream{w.seed, kPurposeForest};
  const Philox4x32Counter r = stream.draw4(world, uint32_t(a * cells_y + b));
  const ForestParams& f = w.forest;
  const Vec3 lo = w.low_m();
  Cylinder c;
  c.x_m = lo.x + f.first_x_m + float(a) * f.spacing_m + uniform_in(-f.jitter_m, f.jitter_m, r.v[0]);
  c.y_m = lo.y + f.first_y_m + float(b) * f.spacing_m + uniform_in(-f.jitter_m, f.jitter_m, r.v[1]);
  c.radius_m = uniform_in(f.radius_min_m, f.radius_max_m, r.v[2]);
  return c;
}

// Whether the point (x, y) of the ground lies inside one of world k's cylinders: the forest's
// occupancy below the trees' height, the same at every z.
AB_HD_INLINE bool forest_column_occupied(const WorldSpec& w, uint64_t world, float x, float y) {
  const ForestParams& f = w.forest;
  const Vec3 lo = w.low_m(), hi = w.high_m();
  const int32_t cells_x = forest_cells(f.first_x_m, hi.x - lo.x, f);
  const int32_t cells_y = forest_cells(f.first_y_m, hi.y - lo.y, f);
  const float reach = f.jitter_m + f.radius_max_m;  // farthest a cylinder reaches from its cell
  // cells whose centre lies within `reach` of p, per axis
  const float ux = (x - lo.x - f.first_x_m) / f.spacing_m;
  const float uy = (y - lo.y - f.first_y_m) / f.spacing_m;
  const float ru = reach / f.spacing_m;
  int32_t a0 = int32_t(ceilf(ux - ru)), a1 = int32_t(floorf(ux + ru));
  int32_t b0 = int32_t(ceilf(uy - ru)), b1 = int32_t(floorf(uy + ru));
  a0 = a0 < 0 ? 0 : a0;
  b0 = b0 < 0 ? 0 : b0;
  a1 = a1 > cells_x - 1 ? cells_x - 1 : a1;
  b1 = b1 > cells_y - 1 ? cells_y - 1 : b1;
  for (int32_t a = a0; a <= a1; ++a) {
    for (int32_t b = b0; b <= b1; ++b) {
      const Cylinder c = forest_cylinder(w, world, a, b, cells_y);
      const float dx = x - c.x_m, dy = y - c.y_m;
      if (dx * dx + dy * dy <= c.radius_m * c.radius_m) return true;
    }
  }
  return false;
}

// Below the trees' height, the column's occupancy (forest_column_occupied, or a table of it).
AB_HD_INLINE bool forest_occupied_given_column(const WorldSpec& w, Vec3 p, bool column_occupied) {
  return !(p.z - w.low_m().z > w.forest.height_m) && column_occupied;
}

AB_HD_INLINE bool forest_occupied(const WorldSpec& w, uint64_t world, Vec3 p) {
  if (p.z - w.low_m().z > w.forest.height_m) return false;
  return forest_column_occupied(w, world, p.x, p.y);
}

}  // namespace aerobatch
