// Minimum-snap trajectories: the closed-form rest-to-rest single segment (coefficients, peak
// velocity 2.1875 D / T, integral of snap squared 100800 D^2 / T^7), multi-segment continuity up
// to snap, waypoints hit exactly, rest at both ends; and the dense solver.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "planners/trajectory/min_snap.h"
#include "planners/trajectory/reference.h"

namespace aerobatch {
namespace {

TEST(DenseSolve, SolvesWithPivoting) {
  // zero leading pivot: needs the row swap
  const std::vector<double> A{0, 2, 1, 1, 1, 1, 3, 0, 1};
  const std::vector<double> x = solve_dense(A, {7, 6, 6}, 3);
  EXPECT_NEAR(x[0], 1.0, 1e-14);
  EXPECT_NEAR(x[1], 2.0, 1e-14);
  EXPECT_NEAR(x[2], 3.0, 1e-14);
  EXPECT_THROW(solve_dense({1, 2, 2, 4}, {1, 2}, 2), std::runtime_error);
}

TEST(MinSnap, SingleSegmentMatchesClosedForm) {
  const double D = 2.5, T = 3.0;
  const std::vector<double> c = min_snap_axis({0.0, D}, {T});
  const double want[8] = {0, 0, 0, 0, 35 * D, -84 * D, 70 * D, -20 * D};
  for (int j = 0; j < 8; ++j) EXPECT_NEAR(c[size_t(j)], want[j], 1e-9 * D) << j;
  MinSnapTrajectory tr = min_snap_through({{0, 0, 0}, {D, 0, 0}}, {}, 1.0, 1.0);
  tr.durations = {T};
  tr.start_times = {0.0, T};
  tr.coeffs[0] = c;
  double vmax = 0, snap2 = 0;
  const int N = 20000;
  for (int i = 0; i <= N; ++i) {
    double d[5];
    tr.eval_axis(0, T * i / N, d);
    vmax = std::fmax(vmax, d[1]);
    const double w = (i == 0 || i == N) ? 1 : (i % 2 ? 4 : 2);  // Simpson
    snap2 += w * d[4] * d[4];
  }
  snap2 *= T / N / 3.0;
  EXPECT_NEAR(vmax, 2.1875 * D / T, 1e-6);
  EXPECT_NEAR(snap2 / (100800.0 * D * D / std::pow(T, 7)), 1.0, 1e-6);
}

TEST(MinSnap, MultiSegmentContinuousUpToSnapAndHitsWaypoints) {
  const std::vector<std::array<double, 3>> wp{
      {0, 0, 1}, {2, 1, 1.5}, {3, -1, 2}, {1, -2, 1}, {0, 0, 1}};
  const std::vector<double> yaw{0.0, 0.5, 1.0, 0.2, 0.0};
  const MinSnapTrajectory tr = min_snap_through(wp, yaw, 2.0, 2.0);
  ASSERT_EQ(tr.durations.size(), 4u);
  for (int a = 0; a < 4; ++a) {
    const std::vector<double>& c = tr.coeffs[size_t(a)];
    for (size_t k = 0; k < wp.size(); ++k) {
      double d[5];
      tr.eval_axis(a, tr.start_times[k], d);
      EXPECT_NEAR(d[0], a < 3 ? wp[k][size_t(a)] : yaw[k], 1e-10) << a << " " << k;
      if (k == 0 || k + 1 == wp.size()) {
        for (int r = 1; r <= 3; ++r) EXPECT_NEAR(d[r], 0.0, 1e-9) << "rest " << a << " " << r;
      }
    }
    for (size_t k = 0; k + 1 < tr.durations.size(); ++k) {  // derivatives 0..4 at interior points
      double left[5], right[5];
      PolyBatchView<double>{c.data() + 8 * k, 1}.eval(0, 0, 1.0, 1.0 / tr.durations[k], left);
      PolyBatchView<double>{c.data() + 8 * (k + 1), 1}.eval(0, 0, 0.0, 1.0 / tr.durations[k + 1],
                                                            right);
      for (int r = 0; r <= 4; ++r)
        EXPECT_NEAR(left[r], right[r], 1e-8 * (1 + std::fabs(left[r])))
            << a << " " << k << " " << r;
    }
  }
}

TEST(MinSnap, BatchViewIsSoA) {
  const std::vector<double> c1 = min_snap_axis({0.0, 1.0}, {2.0}),
                            c2 = min_snap_axis({0.0, 3.0}, {2.0});
  std::vector<double> soa(16);
  for (int j = 0; j < 8; ++j) {
    soa[size_t(2 * j)] = c1[size_t(j)];
    soa[size_t(2 * j + 1)] = c2[size_t(j)];
  }
  double a[5], b[5];
  PolyBatchView<double> v{soa.data(), 2};
  v.eval(0, 0, 0.5, 0.5, a);
  v.eval(1, 0, 0.5, 0.5, b);
  EXPECT_NEAR(a[0], 0.5, 1e-12);
  EXPECT_NEAR(b[0], 1.5, 1e-12);
  EXPECT_NEAR(b[1], 3.0 * a[1], 1e-12);
}

TEST(Reference, AnalyticDerivativesMatchFiniteDifferences) {
  for (const char* kind : {"figure8", "helix"}) {
    AnalyticReference r;
    r.kind = kind;
    const double t = 1.3, h = 1e-5;
    const auto a = r.flat(t - h), b = r.flat(t + h), m = r.flat(t);
    EXPECT_NEAR((b.p.x - a.p.x) / (2 * h), m.v.x, 1e-6) << kind;
    EXPECT_NEAR((b.v.y - a.v.y) / (2 * h), m.a.y, 1e-6) << kind;
    EXPECT_NEAR((b.a.x - a.a.x) / (2 * h), m.j.x, 1e-6) << kind;
    EXPECT_NEAR((b.j.y - a.j.y) / (2 * h), m.s.y, 1e-5) << kind;
    EXPECT_NEAR((b.p.z - a.p.z) / (2 * h), m.v.z, 1e-6) << kind;
  }
}

}  // namespace
}  // namespace aerobatch
