#include "planners/trajectory/reference.h"

#include <cmath>
#include <stdexcept>

namespace aerobatch {

namespace {
// d^r/dt^r of amp * sin(w t + phase), r = 0..4
void sin_derivs(double amp, double w, double t, double phase, double out[5]) {
  const double s = std::sin(w * t + phase), c = std::cos(w * t + phase);
  out[0] = amp * s;
  out[1] = amp * w * c;
  out[2] = -amp * w * w * s;
  out[3] = -amp * w * w * w * c;
  out[4] = amp * w * w * w * w * s;
}
}  // namespace

dyn::FlatOutput<double> AnalyticReference::flat(double t) const {
  const double w = 2.0 * M_PI / period;
  double x[5], y[5], z[5] = {z0, 0, 0, 0, 0};
  if (kind == "figure8") {
    sin_derivs(a, w, t, 0.0, x);
    sin_derivs(b, 2.0 * w, t, 0.0, y);
  } else if (kind == "helix") {
    sin_derivs(a, w, t, M_PI / 2, x);
    sin_derivs(a, w, t, 0.0, y);
    z[0] = z0 + climb * t;
    z[1] = climb;
  } else {
    throw std::invalid_argument("AnalyticReference: unknown kind " + kind);
  }
  dyn::FlatOutput<double> f;
  f.p = dyn::v3(x[0], y[0], z[0]);
  f.v = dyn::v3(x[1], y[1], z[1]);
  f.a = dyn::v3(x[2], y[2], z[2]);
  f.j = dyn::v3(x[3], y[3], z[3]);
  f.s = dyn::v3(x[4], y[4], z[4]);
  f.yaw_c = 1.0;
  f.yaw_s = 0.0;
  f.yaw_rate = 0.0;
  f.yaw_acc = 0.0;
  return f;
}

}  // namespace aerobatch
