// A bracket of a function's sign change along one parameter, f(lo) > 0 >= f(hi) (NaN counts as
// <= 0): shrunk by bisection and closed by one secant step. The sphere trace's refinement of a
// threshold hit (sphere_trace.h) and the solve inside a cell (cell_crossing.h) settle a crossing
// the same way with it.
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"

namespace aerobatch {

struct SignBracket {
  float lo = 0.0f, f_lo = 0.0f, hi = 0.0f, f_hi = 0.0f;

  // puts the sample (x, fx) at the end its sign belongs to; true where that is the high end
  AB_HD_INLINE bool take(float x, float fx) {
    if (fx > 0.0f) {
      lo = x;
      f_lo = fx;
      return false;
    }
    hi = x;
    f_hi = fx;
    return true;
  }
  // `steps` halvings, f sampled at each midpoint
  template <class F>
  AB_HD_INLINE void bisect(const F& f, int32_t steps) {
    for (int32_t k = 0; k < steps; ++k) {
      const float mid = 0.5f * (lo + hi);
      take(mid, f(mid));
    }
  }
  // the secant's zero between the ends: in (lo, hi], since f_lo > 0 >= f_hi
  AB_HD_INLINE float secant() const { return lo + (hi - lo) * (f_lo / (f_lo - f_hi)); }
};

}  // namespace aerobatch
