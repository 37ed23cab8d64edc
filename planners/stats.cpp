#include "planners/stats.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace aerobatch {

double t_quantile_975(int64_t df) {
  static const double kTable[30] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306,
                                    2.262,  2.228, 2.201, 2.179, 2.160, 2.145, 2.131, 2.120,
                                    2.110,  2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
                                    2.060,  2.056, 2.052, 2.048, 2.045, 2.042};
  const double z = 1.959963984540054;
  if (df < 1) return 0.0;
  if (df <= 30) return kTable[df - 1];
  if (df > 1000) return z;
  const double v = double(df);
  const double z3 = z * z * z, z5 = z3 * z * z, z7 = z5 * z * z, z9 = z7 * z * z;
  const double g1 = (z3 + z) / 4.0;
  const double g2 = (5 * z5 + 16 * z3 + 3 * z) / 96.0;
  const double g3 = (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / 384.0;
  const double g4 = (79 * z9 + 776 * z7 + 1482 * z5 - 1920 * z3 - 945 * z) / 92160.0;
  return z + g1 / v + g2 / (v * v) + g3 / (v * v * v) + g4 / (v * v * v * v);
}

MeanCi mean_ci(const std::vector<double>& v) {
  MeanCi m;
  m.n = int64_t(v.size());
  if (m.n == 0) return m;
  double s = 0.0;
  for (double x : v) s += x;
  m.mean = s / double(m.n);
  if (m.n < 2) return m;
  double ss = 0.0;
  for (double x : v) ss += (x - m.mean) * (x - m.mean);
  m.sd = std::sqrt(ss / double(m.n - 1));
  m.half_width = t_quantile_975(m.n - 1) * m.sd / std::sqrt(double(m.n));
  return m;
}

PairedDiff paired_diff(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) throw std::invalid_argument("paired_diff: sizes differ");
  std::vector<double> d(a.size());
  for (size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
  PairedDiff p;
  p.diff = mean_ci(d);
  if (p.diff.n >= 2) {
    const double se = p.diff.sd / std::sqrt(double(p.diff.n));
    p.t = se > 0.0 ? p.diff.mean / se
                   : (p.diff.mean == 0.0
                          ? 0.0
                          : std::copysign(std::numeric_limits<double>::infinity(), p.diff.mean));
  }
  return p;
}

WelchDiff welch_diff(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() < 2 || b.size() < 2) throw std::invalid_argument("welch_diff: fewer than 2 values");
  const MeanCi ma = mean_ci(a), mb = mean_ci(b);
  const double va = ma.sd * ma.sd / double(ma.n), vb = mb.sd * mb.sd / double(mb.n);
  WelchDiff w;
  w.diff = ma.mean - mb.mean;
  w.se = std::sqrt(va + vb);
  if (!(w.se > 0.0)) return w;  // both constant: no interval
  const double den = va * va / double(ma.n - 1) + vb * vb / double(mb.n - 1);
  w.df = int64_t(std::floor((va + vb) * (va + vb) / den));
  w.half_width = t_quantile_975(w.df) * w.se;
  w.t = w.diff / w.se;
  return w;
}

}  // namespace aerobatch
