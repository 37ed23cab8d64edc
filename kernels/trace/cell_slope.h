// What a sample tells a sphere trace about its cell (kernels/trace/sphere_trace.h, the cell-slope
// stride): the value, the most the field can fall per metre along the ray while the ray stays in
// the cell, and how far it stays. For the trilinear ESDF (kernels/trace/esdf_field.h: cell_slope,
// CellSlopeOf) the slope is sum over axes of |dir_a| max |corner difference_a| / resolution, at
// most the global bound inv_l1_lipschitz allows and, far from a surface or along one, well below
// it on some axes: strides grow, with the same guarantee.
#pragma once

#include <cmath>

#include "kernels/core/host_device.h"
#include "kernels/core/vec3.h"

namespace aerobatch {

struct CellSlope {
  float value_m = 0.0f;
  float slope = 0.0f;   // |d value / dt| along the ray in the cell, at most (rounded up)
  float exit_m = 0.0f;  // how far the ray stays in the cell, at least (rounded down)
};

// What a trace fixes for its ray: |dir| and how far the ray goes per unit of cell weight along
// each axis (resolution / |dir_a|; infinite along an axis the ray does not move on).
struct CellSlopeRay {
  Vec3 dir, abs_dir, per_weight_m;
};

AB_HD_INLINE CellSlopeRay cell_slope_ray(Vec3 dir, float resolution_m) {
  CellSlopeRay r;
  r.dir = dir;
  r.abs_dir = make_vec3(fabsf(dir.x), fabsf(dir.y), fabsf(dir.z));
  const auto per = [&](float a) { return a > 0.0f ? resolution_m / a : INFINITY; };
  r.per_weight_m = make_vec3(per(r.abs_dir.x), per(r.abs_dir.y), per(r.abs_dir.z));
  return r;
}

}  // namespace aerobatch
