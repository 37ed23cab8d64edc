#include "planners/trajectory/min_snap.h"

#include <cmath>
#include <stdexcept>

namespace aerobatch {

std::vector<double> solve_dense(std::vector<double> A, std::vector<double> b, int n) {
  for (int c = 0; c < n; ++c) {
    int piv = c;
    double best = std::fabs(A[size_t(c) * n + c]);
    for (int r = c + 1; r < n; ++r) {
      const double v = std::fabs(A[size_t(r) * n + c]);
      if (v > best) {
        best = v;
        piv = r;
      }
    }
    if (!(best > 1e-300)) throw std::runtime_error("solve_dense: singular matrix");
    if (piv != c) {
      for (int k = 0; k < n; ++k) std::swap(A[size_t(c) * n + k], A[size_t(piv) * n + k]);
      std::swap(b[size_t(c)], b[size_t(piv)]);
    }
    for (int r = c + 1; r < n; ++r) {
      const double f = A[size_t(r) * n + c] / A[size_t(c) * n + c];
      if (f == 0.0) continue;
      for (int k = c; k < n; ++k) A[size_t(r) * n + k] -= f * A[size_t(c) * n + k];
      b[size_t(r)] -= f * b[size_t(c)];
    }
  }
  std::vector<double> x(static_cast<size_t>(n), 0.0);
  for (int r = n - 1; r >= 0; --r) {
    double s = b[size_t(r)];
    for (int k = r + 1; k < n; ++k) s -= A[size_t(r) * n + k] * x[size_t(k)];
    x[size_t(r)] = s / A[size_t(r) * n + r];
  }
  return x;
}

namespace {

// d^r/dtau^r of tau^j at tau
double dpow(int j, int r, double tau) {
  if (r > j) return 0.0;
  double f = 1.0;
  for (int m = 0; m < r; ++m) f *= double(j - m);
  return f * std::pow(tau, j - r);
}

}  // namespace

std::vector<double> min_snap_axis(const std::vector<double>& points, const std::vector<double>& T) {
  const int M = int(T.size());
  if (M < 1 || int(points.size()) != M + 1)
    throw std::invalid_argument("min_snap_axis: need M >= 1 durations and M + 1 points");
  const int n = 8 * M;
  std::vector<double> A(size_t(n) * n, 0.0), b(size_t(n), 0.0);
  int row = 0;
  auto set = [&](int seg, int j, double v) { A[size_t(row) * n + 8 * seg + j] += v; };
  for (int k = 0; k < M; ++k) {  // positions at both ends of each segment
    for (int j = 0; j < 8; ++j) set(k, j, dpow(j, 0, 0.0));
    b[size_t(row++)] = points[size_t(k)];
    for (int j = 0; j < 8; ++j) set(k, j, dpow(j, 0, 1.0));
    b[size_t(row++)] = points[size_t(k + 1)];
  }
  for (int r = 1; r <= 3; ++r) {  // rest at both ends (scaled by T^r: zero either way)
    for (int j = 0; j < 8; ++j) set(0, j, dpow(j, r, 0.0));
    ++row;
    for (int j = 0; j < 8; ++j) set(M - 1, j, dpow(j, r, 1.0));
    ++row;
  }
  for (int k = 0; k + 1 < M; ++k) {  // continuity of derivatives 1..6 at interior points
    for (int r = 1; r <= 6; ++r) {
      // p_k^(r)(1) / T_k^r = p_{k+1}^(r)(0) / T_{k+1}^r, multiplied by T_k^r
      const double ratio = std::pow(T[size_t(k)] / T[size_t(k + 1)], r);
      for (int j = 0; j < 8; ++j) set(k, j, dpow(j, r, 1.0));
      for (int j = 0; j < 8; ++j) set(k + 1, j, -ratio * dpow(j, r, 0.0));
      ++row;
    }
  }
  return solve_dense(std::move(A), std::move(b), n);
}

double trapezoid_time(double L, double v_max, double a_max) {
  if (L <= 0.0) return 0.0;
  if (L >= v_max * v_max / a_max) return L / v_max + v_max / a_max;
  return 2.0 * std::sqrt(L / a_max);
}

MinSnapTrajectory min_snap_through(const std::vector<std::array<double, 3>>& waypoints,
                                   const std::vector<double>& yaw, double v_max, double a_max,
                                   double time_scale) {
  if (waypoints.size() < 2) throw std::invalid_argument("min_snap_through: need >= 2 waypoints");
  if (!yaw.empty() && yaw.size() != waypoints.size())
    throw std::invalid_argument("min_snap_through: one yaw per waypoint");
  const size_t M = waypoints.size() - 1;
  MinSnapTrajectory tr;
  tr.start_times.push_back(0.0);
  for (size_t k = 0; k < M; ++k) {
    double L2 = 0.0;
    for (int a = 0; a < 3; ++a) {
      const double d = waypoints[k + 1][size_t(a)] - waypoints[k][size_t(a)];
      L2 += d * d;
    }
    double Tk = time_scale * trapezoid_time(std::sqrt(L2), v_max, a_max);
    if (!yaw.empty()) {  // yaw at most 1 rad/s on average
      const double dy = std::fabs(yaw[k + 1] - yaw[k]);
      if (Tk < dy) Tk = dy;
    }
    if (Tk < 0.2) Tk = 0.2;
    tr.durations.push_back(Tk);
    tr.start_times.push_back(tr.start_times.back() + Tk);
  }
  for (int a = 0; a < 4; ++a) {
    std::vector<double> pts(M + 1, 0.0);
    for (size_t k = 0; k <= M; ++k)
      pts[k] = a < 3 ? waypoints[k][size_t(a)] : (yaw.empty() ? 0.0 : yaw[k]);
    tr.coeffs[size_t(a)] = min_snap_axis(pts, tr.durations);
  }
  return tr;
}

void MinSnapTrajectory::eval_axis(int a, double t, double out[5]) const {
  const int M = int(durations.size());
  if (t < 0.0) t = 0.0;
  if (t > total_time()) t = total_time();
  int k = 0;
  while (k + 1 < M && t >= start_times[size_t(k + 1)]) ++k;
  const double Tk = durations[size_t(k)];
  const double tau = (t - start_times[size_t(k)]) / Tk;
  PolyBatchView<double> v{coeffs[size_t(a)].data() + 8 * k, 1};
  v.eval(0, 0, tau, 1.0 / Tk, out);
}

dyn::FlatOutput<double> MinSnapTrajectory::flat(double t) const {
  double d[4][5];
  for (int a = 0; a < 4; ++a) eval_axis(a, t, d[a]);
  dyn::FlatOutput<double> f;
  f.p = dyn::v3(d[0][0], d[1][0], d[2][0]);
  f.v = dyn::v3(d[0][1], d[1][1], d[2][1]);
  f.a = dyn::v3(d[0][2], d[1][2], d[2][2]);
  f.j = dyn::v3(d[0][3], d[1][3], d[2][3]);
  f.s = dyn::v3(d[0][4], d[1][4], d[2][4]);
  f.yaw_c = std::cos(d[3][0]);
  f.yaw_s = std::sin(d[3][0]);
  f.yaw_rate = d[3][1];
  f.yaw_acc = d[3][2];
  return f;
}

}  // namespace aerobatch
