// The deterministic log and cube root against the C library, the RRT* radius (gamma above the
// Karaman-Frazzoli bound, the (log n / n)^(1/3) shrink, the cap at eta) and the t quantile.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <stdexcept>
#include <vector>

#include "kernels/core/det_math.h"
#include "planners/rrt.h"
#include "planners/stats.h"

namespace aerobatch {
namespace {

TEST(PlanMath, DetLogMatchesStdLog) {
  std::mt19937_64 rng(7);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double u = double(rng() >> 11) * 0x1p-53;
    const double x = std::exp((u - 0.5) * 1200.0);  // 1e-260 .. 1e260
    const double ref = std::log(x);
    const double err = std::fabs(det_log(x) - ref) / std::max(1.0, std::fabs(ref));
    worst = std::max(worst, err);
  }
  for (int n = 1; n <= 100000; n += 7) {  // the counts the radius takes logs of
    const double ref = std::log(double(n));
    worst = std::max(worst, std::fabs(det_log(double(n)) - ref) / std::max(1.0, std::fabs(ref)));
  }
  EXPECT_LT(worst, 1e-12);
  EXPECT_EQ(det_log(1.0), 0.0);
  EXPECT_LT(det_log(0.0), -1e299);
  EXPECT_LT(det_log(-1.0), -1e299);
}

TEST(PlanMath, DetCbrtMatchesStdCbrt) {
  std::mt19937_64 rng(8);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double u = double(rng() >> 11) * 0x1p-53;
    const double x = std::exp((u - 0.5) * 1200.0) * ((i & 1) ? -1.0 : 1.0);
    worst = std::max(worst, std::fabs(det_cbrt(x) - std::cbrt(x)) / std::fabs(std::cbrt(x)));
  }
  EXPECT_LT(worst, 1e-12);
  EXPECT_EQ(det_cbrt(0.0), 0.0);
  EXPECT_EQ(det_cbrt(27.0), 3.0);
  EXPECT_EQ(det_cbrt(-8.0), -2.0);
  EXPECT_NEAR(det_cbrt(5e-320), std::cbrt(5e-320), 1e-6 * std::cbrt(5e-320));  // subnormal
}

TEST(PlanMath, GammaIsAboveTheBound) {
  const double mu = 17943.0;
  const double bound =
      std::pow(2.0 * (1.0 + 1.0 / 3.0), 1.0 / 3.0) * std::pow(mu / (4.0 * M_PI / 3.0), 1.0 / 3.0);
  EXPECT_NEAR(rrt_gamma_star(mu), bound, 1e-9 * bound);
  PlannerParams p;
  EXPECT_GT(double(p.gamma_scale) * rrt_gamma_star(mu), bound);
  // the box volume floors mu
  EXPECT_EQ(radius_volume_m3(100.0, make_vec3(0, 0, 0), make_vec3(10, 10, 10)), 1000.0);
  EXPECT_EQ(radius_volume_m3(2000.0, make_vec3(0, 0, 0), make_vec3(10, 10, 10)), 2000.0);
}

TEST(PlanMath, RadiusShrinksLikeLogNOverNAndIsCappedAtEta) {
  const double gamma = 1.1 * rrt_gamma_star(17943.0);
  const float eta = 2.0f;
  EXPECT_EQ(rrt_star_radius(gamma, 2, eta), eta);  // large at small n: capped
  float prev = eta;
  for (int n = 2; n <= 1000000; n = n * 3 / 2 + 1) {
    const float r = rrt_star_radius(gamma, n, eta);
    EXPECT_LE(r, eta);
    EXPECT_LE(r, prev) << n;  // monotone non-increasing for n >= 3
    const double ref = gamma * std::cbrt(std::log(double(n)) / double(n));
    if (ref < double(eta)) {
      EXPECT_NEAR(double(r), ref, 1e-6 * ref) << n;
    } else {
      EXPECT_EQ(r, eta) << n;
    }
    prev = r;
  }
  // the shrink factor itself, in 3-D: (log n / n)^(1/3) = 0.049 at n = 1e5 (seed write-up table)
  EXPECT_NEAR(det_cbrt(det_log(1e5) / 1e5), 0.0486, 5e-4);
  EXPECT_LT(rrt_star_radius(gamma, 100000, eta), eta);
}

// The per-plan radius skips the formula only where the cap decides: bit for bit rrt_star_radius
// at every n up to 300,000 and around where the cap stops, for gammas whose cap ends early (n of
// tens to thousands), a map's (past a 4000-iteration tree), and edge cases (0, huge, NaN).
TEST(PlanMath, PerPlanRadiusIsTheFormulaBitForBit) {
  const float eta = 2.0f;
  // gamma whose exact cap ends at n = m: eta / (log m / m)^(1/3)
  const auto ends_at = [&](double m) { return double(eta) / std::cbrt(std::log(m) / m); };
  struct Case {
    double gamma;
    int32_t lo, hi;  // where capped_through must fall
  };
  const Case cases[] = {{ends_at(40.0), 38, 40},
                        {ends_at(1000.0), 990, 1000},
                        {ends_at(123457.0), 123000, 123457},
                        {1.1 * rrt_gamma_star(17943.0), 4001, 2147483647},  // past 4000 iterations
                        {0.5, 2, 2},                                        // capped nowhere
                        {0.0, 2, 2},
                        {1e300, 2147483647, 2147483647},
                        {std::nan(""), 2, 2}};
  for (const Case& c : cases) {
    SCOPED_TRACE("gamma " + std::to_string(c.gamma));
    const RrtStarRadius radius = rrt_star_radius_for(c.gamma, eta);
    EXPECT_GE(radius.capped_through, c.lo);
    EXPECT_LE(radius.capped_through, c.hi);
    const auto same = [&](int32_t n) {
      const float a = radius(n), b = rrt_star_radius(c.gamma, n, eta);
      return std::memcmp(&a, &b, sizeof a) == 0;
    };
    int32_t wrong = 0;
    for (int32_t n = 1; n <= 300000; ++n) wrong += !same(n);
    const int64_t t = radius.capped_through;
    for (int64_t n = t - 5000; n <= t + 5000; ++n)
      if (n >= 1 && n <= 2147483647) wrong += !same(int32_t(n));
    for (int64_t n = 300000; n <= 2147483647; n = n * 5 / 4 + 7) wrong += !same(int32_t(n));
    wrong += !same(2147483647);
    EXPECT_EQ(wrong, 0);
  }
}

// A uniform sample of the spheroid of transverse diameter c has path length L = |x - s| + |x - g|
// with CDF t (t^2 - c_min^2) / (c (c^2 - c_min^2)) on [c_min, c] (FACTS.md): a KS test of the
// direct sampler (unit ball, semi-axes, Householder reflection), for several start-goal
// directions, including ones with a negative x component and an axis-aligned one.
TEST(PlanInformed, SpheroidSamplesHaveTheExactPathLengthDistribution) {
  const RandomStream rs{123, kPurposePlanner};
  const Vec3 starts[] = {make_vec3(2, 2, 5), make_vec3(34, 15, 6), make_vec3(0, 0, 0)};
  const Vec3 goals[] = {make_vec3(36, 36, 5), make_vec3(4, 15, 6), make_vec3(0, 0, 10)};
  for (int k = 0; k < 3; ++k) {
    const InformedFrame f = informed_frame(starts[k], goals[k]);
    const double c_min = double(f.c_min), c = 1.3 * c_min;
    const int n = 20000;
    std::vector<double> len;
    uint32_t draw = 0;
    for (int i = 0; i < n; ++i) {
      uint32_t used = 0;
      const Vec3 u = uniform_in_unit_ball(rs, uint64_t(k), draw, &used);
      draw += used;
      const Vec3 x = spheroid_point(f, float(c), u);
      const Vec3 a = x - starts[k], b = x - goals[k];
      len.push_back(std::sqrt(double(dot(a, a))) + std::sqrt(double(dot(b, b))));
    }
    std::sort(len.begin(), len.end());
    double d = 0.0;
    for (int i = 0; i < n; ++i) {
      const double t = std::min(std::max(len[size_t(i)], c_min), c);
      const double cdf = t * (t * t - c_min * c_min) / (c * (c * c - c_min * c_min));
      d = std::max(d, std::max(std::fabs(cdf - double(i) / n), std::fabs(cdf - double(i + 1) / n)));
      ASSERT_LE(len[size_t(i)], c * (1.0 + 1e-5));
    }
    EXPECT_LT(d, 1.63 / std::sqrt(double(n))) << k;  // KS at alpha = 0.01
  }
}

TEST(PlanStats, TQuantile) {
  EXPECT_NEAR(t_quantile_975(1), 12.706, 1e-3);
  EXPECT_NEAR(t_quantile_975(39), 2.0227, 2e-4);
  EXPECT_NEAR(t_quantile_975(60), 2.0003, 2e-4);
  EXPECT_NEAR(t_quantile_975(120), 1.9799, 2e-4);
  EXPECT_NEAR(t_quantile_975(1000), 1.9623, 2e-4);
  EXPECT_NEAR(t_quantile_975(100000), 1.95996, 1e-5);
  // continuity at the table's end
  EXPECT_NEAR(t_quantile_975(30), t_quantile_975(31), 0.01);
  const MeanCi m = mean_ci({1.0, 2.0, 3.0, 4.0});
  EXPECT_DOUBLE_EQ(m.mean, 2.5);
  EXPECT_NEAR(m.half_width, 3.182 * std::sqrt(5.0 / 3.0) / 2.0, 1e-9);
  const PairedDiff d = paired_diff({3, 4, 6}, {1, 2, 3});
  EXPECT_NEAR(d.diff.mean, 7.0 / 3.0, 1e-12);
  EXPECT_GT(d.t, 0.0);
}

// By hand: a = {1, 2, 3, 4} (mean 2.5, variance 5/3), b = {2, 4, 6} (mean 4, variance 4):
// se^2 = (5/3)/4 + 4/3 = 1.75, df = 1.75^2 / ((5/12)^2 / 3 + (4/3)^2 / 2) = 3.23 -> 3.
TEST(PlanStats, WelchDifference) {
  const WelchDiff w = welch_diff({1, 2, 3, 4}, {2, 4, 6});
  EXPECT_NEAR(w.diff, -1.5, 1e-12);
  EXPECT_NEAR(w.se, std::sqrt(1.75), 1e-12);
  EXPECT_EQ(w.df, 3);
  EXPECT_NEAR(w.half_width, 3.182 * std::sqrt(1.75), 1e-9);
  EXPECT_NEAR(w.t, -1.5 / std::sqrt(1.75), 1e-12);
  // equal variances and sizes: df = 2 (n - 1)
  EXPECT_EQ(welch_diff({1, 2, 3}, {4, 5, 6}).df, 4);
  EXPECT_THROW(welch_diff({1}, {2, 3}), std::invalid_argument);
}

}  // namespace
}  // namespace aerobatch
