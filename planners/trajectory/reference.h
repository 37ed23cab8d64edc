// Built-in analytic references, evaluated on the host in double (library sin/cos are fine here:
// the values are computed once per step on the host and handed to every backend alike).
//  figure8: x = A sin(w t), y = B sin(2 w t), z = z0, yaw 0; A = 1 m, B = 0.5 m, period 6 s.
//  helix:   x = r cos(w t), y = r sin(w t), z = z0 + c t, yaw 0; r = 1 m, period 6 s, c = 0.1 m/s.
#pragma once

#include <string>

#include "kernels/dynamics/flatness.h"

namespace aerobatch {

struct AnalyticReference {
  std::string kind;  // "figure8" | "helix"
  double a = 1.0, b = 0.5, period = 6.0, z0 = 1.0, climb = 0.1;
  dyn::FlatOutput<double> flat(double t) const;
};

template <class T, class U>
dyn::FlatOutput<T> cast_flat(const dyn::FlatOutput<U>& f) {
  auto c = [](dyn::V3<U> v) { return dyn::v3(T(v.x), T(v.y), T(v.z)); };
  return dyn::FlatOutput<T>{c(f.p),     c(f.v),     c(f.a),        c(f.j),      c(f.s),
                            T(f.yaw_c), T(f.yaw_s), T(f.yaw_rate), T(f.yaw_acc)};
}

}  // namespace aerobatch
