// Clipping a ray to an axis-aligned box (the slab method), for traces that must stay in a grid.
#pragma once

#include "kernels/core/host_device.h"
#include "kernels/core/vec3.h"

namespace aerobatch {

namespace ray_box_detail {

// Narrows [*t0, *t1] to where o + t d lies in [lo, hi] on one axis; false when it never does.
// d == 0 is taken exactly (no division): the ray is inside the slab for every t or for none.
// A tiny nonzero d may give +-inf bounds; min and max handle them and no inf is returned from an
// overlapping span (*t0 >= 0 and *t1 <= the caller's t_max stay finite).
AB_HD_INLINE bool clip_axis(float o, float d, float lo, float hi, float* t0, float* t1) {
  if (d == 0.0f) return o >= lo && o <= hi;
  float a = (lo - o) / d, b = (hi - o) / d;
  if (a > b) {
    const float swap = a;
    a = b;
    b = swap;
  }
  if (a > *t0) *t0 = a;
  if (b < *t1) *t1 = b;
  return true;
}

}  // namespace ray_box_detail

// The span [*t_begin, *t_end] of t in [0, t_max] with origin + t * dir in the closed box
// [lo, hi]. Returns false when the span is empty (the ray misses the box, or leaves it before
// t = 0). An origin inside the box gives *t_begin == 0 exactly (every near bound is <= 0).
AB_HD_INLINE bool clip_ray_to_box(Vec3 origin, Vec3 dir, Vec3 lo, Vec3 hi, float t_max,
                                  float* t_begin, float* t_end) {
  float t0 = 0.0f, t1 = t_max;
  if (!ray_box_detail::clip_axis(origin.x, dir.x, lo.x, hi.x, &t0, &t1)) return false;
  if (!ray_box_detail::clip_axis(origin.y, dir.y, lo.y, hi.y, &t0, &t1)) return false;
  if (!ray_box_detail::clip_axis(origin.z, dir.z, lo.z, hi.z, &t0, &t1)) return false;
  *t_begin = t0;
  *t_end = t1;
  return t0 <= t1;
}

}  // namespace aerobatch
