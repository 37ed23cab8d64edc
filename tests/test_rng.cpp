// Tests for the Philox generator, the keyed stream contract and the samplers built on them.
//
// Statistical tests use fixed seeds, so they are deterministic; thresholds sit at p = 1e-6 (or
// alpha = 0.001 for KS) so a correct sampler would fail them only by an unlucky choice of seed.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <tuple>
#include <vector>

#include "kernels/core/philox.h"
#include "kernels/core/sampling.h"

namespace aerobatch {
namespace {

constexpr double kChiSquareP = 1e-6;

// ---- Chi-square distribution helpers --------------------------------------------------------

// Regularized upper incomplete gamma Q(a, x) (series below a + 1, Lentz continued fraction
// above), accurate to ~1e-14: plenty for picking a test threshold.
double regularized_gamma_q(double a, double x) {
  if (x <= 0.0) return 1.0;
  const double log_prefix = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1.0) {
    double term = 1.0 / a;
    double sum = term;
    for (int n = 1; n < 10000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::fabs(term) < std::fabs(sum) * 1e-16) break;
    }
    return 1.0 - sum * std::exp(log_prefix);
  }
  const double tiny = 1e-300;
  double b = x + 1.0 - a;
  double c = 1.0 / tiny;
  double d = 1.0 / b;
  double h = d;
  for (int i = 1; i < 10000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::fabs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::fabs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::fabs(delta - 1.0) < 1e-16) break;
  }
  return std::exp(log_prefix) * h;
}

double chi_square_upper_tail(int dof, double statistic) {
  return regularized_gamma_q(0.5 * dof, 0.5 * statistic);
}

// Smallest statistic whose upper-tail probability is at most p (bisection; the tail is monotone).
double chi_square_critical(int dof, double p) {
  double lo = 0.0;
  double hi = dof + 100.0 * std::sqrt(2.0 * dof) + 100.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (chi_square_upper_tail(dof, mid) > p ? lo : hi) = mid;
  }
  return hi;
}

double chi_square_statistic(const std::vector<int64_t>& counts, double expected_per_bin) {
  double statistic = 0.0;
  for (int64_t count : counts) {
    const double diff = static_cast<double>(count) - expected_per_bin;
    statistic += diff * diff / expected_per_bin;
  }
  return statistic;
}

TEST(ChiSquareHelper, MatchesClosedFormsAndTables) {
  // For even dof 2k the tail is exp(-x/2) * sum_{i<k} (x/2)^i / i!.
  for (double x : {0.5, 3.0, 10.0, 40.0}) {
    EXPECT_NEAR(chi_square_upper_tail(2, x), std::exp(-0.5 * x), 1e-12);
    EXPECT_NEAR(chi_square_upper_tail(4, x), std::exp(-0.5 * x) * (1.0 + 0.5 * x), 1e-12);
  }
  // Reference critical values at p = 1e-6 (mpmath, 30 digits). The often-quoted 128.8 for 63 dof
  // is the p ~ 2e-6 point, slightly stricter than the threshold these tests use.
  EXPECT_NEAR(chi_square_critical(7, kChiSquareP), 40.521831, 1e-5);
  EXPECT_NEAR(chi_square_critical(63, kChiSquareP), 131.369702, 1e-5);
  EXPECT_NEAR(chi_square_critical(511, kChiSquareP), 677.599720, 1e-5);
  EXPECT_NEAR(chi_square_upper_tail(63, chi_square_critical(63, kChiSquareP)), kChiSquareP, 1e-9);
}

// ---- Philox4x32-10 ----------------------------------------------------------------------------

struct PhiloxVector {
  Philox4x32Counter counter;
  Philox4x32Key key;
  Philox4x32Counter expected;
};

// Random123 kat_vectors, philox4x32_10 entries.
const PhiloxVector kPhiloxVectors[] = {
    {{{0x00000000u, 0x00000000u, 0x00000000u, 0x00000000u}},
     {{0x00000000u, 0x00000000u}},
     {{0x6627e8d5u, 0xe169c58du, 0xbc57ac4cu, 0x9b00dbd8u}}},
    {{{0xffffffffu, 0xffffffffu, 0xffffffffu, 0xffffffffu}},
     {{0xffffffffu, 0xffffffffu}},
     {{0x408f276du, 0x41c83b0eu, 0xa20bc7c6u, 0x6d5451fdu}}},
    {{{0x243f6a88u, 0x85a308d3u, 0x13198a2eu, 0x03707344u}},
     {{0xa4093822u, 0x299f31d0u}},
     {{0xd16cfe09u, 0x94fdccebu, 0x5001e420u, 0x24126ea1u}}},
};

void expect_block_eq(const Philox4x32Counter& actual, const Philox4x32Counter& expected) {
  for (int i = 0; i < 4; ++i) EXPECT_EQ(actual.v[i], expected.v[i]) << "lane " << i;
}

TEST(Philox, KnownAnswerVectors) {
  for (const PhiloxVector& vec : kPhiloxVectors) {
    expect_block_eq(philox4x32_10(vec.counter, vec.key), vec.expected);
  }
}

// The stream layout must reproduce the same vectors: this pins the documented
// key = {seed lo, seed hi}, counter = {index lo, index hi, purpose, draw} contract.
TEST(RandomStream, LayoutMatchesContract) {
  for (const PhiloxVector& vec : kPhiloxVectors) {
    const RandomStream stream{(static_cast<uint64_t>(vec.key.v[1]) << 32) | vec.key.v[0],
                              vec.counter.v[2]};
    const uint64_t index = (static_cast<uint64_t>(vec.counter.v[1]) << 32) | vec.counter.v[0];
    expect_block_eq(stream.draw4(index, vec.counter.v[3]), vec.expected);
  }
}

TEST(RandomStream, SameInputsGiveSameOutputs) {
  const RandomStream a{0x0123456789abcdefull, 7u};
  const RandomStream b{0x0123456789abcdefull, 7u};
  for (uint64_t index : {0ull, 1ull, 0xfedcba9876543210ull}) {
    for (uint32_t draw : {0u, 5u, 0xffffffffu}) {
      expect_block_eq(a.draw4(index, draw), b.draw4(index, draw));
    }
  }
}

TEST(RandomStream, EveryFieldChangesTheOutput) {
  using Block = std::array<uint32_t, 4>;
  const auto to_block = [](const Philox4x32Counter& c) {
    return Block{c.v[0], c.v[1], c.v[2], c.v[3]};
  };
  // Values exercise both 32-bit halves of seed and index.
  const uint64_t seeds[] = {0ull, 1ull, 1ull << 32, 0x9e3779b97f4a7c15ull};
  const uint32_t purposes[] = {0u, 1u, 2u, 0x80000000u};
  const uint64_t indices[] = {0ull, 1ull, 1ull << 32, ~0ull};
  const uint32_t draws[] = {0u, 1u, 2u, 0xffffffffu};
  std::set<Block> seen;
  int tuples = 0;
  for (uint64_t seed : seeds) {
    for (uint32_t purpose : purposes) {
      const RandomStream stream{seed, purpose};
      for (uint64_t index : indices) {
        for (uint32_t draw : draws) {
          seen.insert(to_block(stream.draw4(index, draw)));
          ++tuples;
        }
      }
    }
  }
  // 256 distinct tuples must give 256 distinct 128-bit blocks (a collision would be a bug: the
  // chance by accident is ~2^-113).
  EXPECT_EQ(static_cast<int>(seen.size()), tuples);
}

// ---- Scalar uniforms ------------------------------------------------------------------------

TEST(UniformFloat, EndpointsAndGrid) {
  EXPECT_EQ(uniform_float(0u), 0.0f);
  EXPECT_EQ(uniform_float(0xFFFFFFFFu), 1.0f - std::ldexp(1.0f, -24));
  EXPECT_EQ(uniform_float(0xFFFFFFFFu), std::nextafter(1.0f, 0.0f));
  EXPECT_EQ(uniform_float(0x80000000u), 0.5f);
  EXPECT_EQ(uniform_float(0x000000FFu), 0.0f);  // low 8 bits are discarded
  EXPECT_EQ(uniform_float(0x00000100u), std::ldexp(1.0f, -24));
}

TEST(UniformDouble, EndpointsAndGrid) {
  EXPECT_EQ(uniform_double(0u, 0u), 0.0);
  EXPECT_EQ(uniform_double(0xFFFFFFFFu, 0xFFFFFFFFu), 1.0 - std::ldexp(1.0, -53));
  EXPECT_EQ(uniform_double(0xFFFFFFFFu, 0xFFFFFFFFu), std::nextafter(1.0, 0.0));
  EXPECT_EQ(uniform_double(0x80000000u, 0u), 0.5);
  EXPECT_EQ(uniform_double(0u, 0x000007FFu), 0.0);  // low 11 bits are discarded
  EXPECT_EQ(uniform_double(0u, 0x00000800u), std::ldexp(1.0, -53));
}

TEST(NextFloatDown, MatchesNextafter) {
  const float inf = std::numeric_limits<float>::infinity();
  for (float x :
       {1.0f, 2.0f, 0.3f, -1.0f, -2.0f, -0.3f, 1e-40f, -1e-40f, std::numeric_limits<float>::min(),
        std::numeric_limits<float>::max(), -std::numeric_limits<float>::max(), inf}) {
    EXPECT_EQ(next_float_down(x), std::nextafter(x, -inf)) << x;
  }
  const float below_zero = -std::numeric_limits<float>::denorm_min();
  EXPECT_EQ(next_float_down(0.0f), below_zero);
  EXPECT_EQ(next_float_down(-0.0f), below_zero);
}

TEST(UniformIn, StartsAtLo) {
  EXPECT_EQ(uniform_in(-3.0f, 5.0f, 0u), -3.0f);
  EXPECT_EQ(uniform_in(1.0f, 2.0f, 0u), 1.0f);
}

TEST(UniformIn, NeverReturnsHiWhenRoundingReachesIt) {
  const uint32_t max_bits = 0xFFFFFFFFu;
  // 1 + (1 - 2^-24) ties between 2 - 2^-23 and 2, and ties-to-even picks 2: confirm the naive
  // formula really hits hi, so the clamp is being exercised.
  const volatile float naive = 1.0f + 1.0f * uniform_float(max_bits);
  ASSERT_EQ(naive, 2.0f);
  EXPECT_EQ(uniform_in(1.0f, 2.0f, max_bits), std::nextafter(2.0f, 0.0f));
  // The mirror case below zero: -2 + (1 - 2^-24) ties to -1.
  EXPECT_EQ(uniform_in(-2.0f, -1.0f, max_bits), std::nextafter(-1.0f, -2.0f));

  // Many ranges with the largest inputs: always in [lo, hi).
  const RandomStream stream{42u, 1u};
  int clamped = 0;
  for (uint64_t i = 0; i < 20000; ++i) {
    const Philox4x32Counter bits = stream.draw4(i, 0u);
    const float scale = std::ldexp(1.0f, static_cast<int>(bits.v[2] % 40u) - 20);
    float lo = (uniform_float(bits.v[0]) - 0.5f) * scale;
    float hi = (uniform_float(bits.v[1]) - 0.5f) * scale;
    if (lo > hi) std::swap(lo, hi);
    if (!(lo < hi)) continue;
    for (uint32_t top = 0xFFFFFFFFu; top >= 0xFFFFF000u; top -= 0x100u) {
      const float value = uniform_in(lo, hi, top);
      ASSERT_GE(value, lo) << lo << " " << hi << " " << top;
      ASSERT_LT(value, hi) << lo << " " << hi << " " << top;
      if (value == next_float_down(hi)) ++clamped;
    }
  }
  EXPECT_GT(clamped, 0);  // the sweep does include ranges where the top values land next to hi
}

TEST(UniformFloat, ChiSquareOver64Bins) {
  constexpr int kBins = 64;
  constexpr int64_t kDraws = 1000000;
  const RandomStream stream{0x5eedull, 11u};
  std::vector<int64_t> counts(kBins, 0);
  // All four lanes, so each lane of the generator is exercised.
  for (int64_t i = 0; i < kDraws / 4; ++i) {
    const Philox4x32Counter bits = stream.draw4(static_cast<uint64_t>(i), 0u);
    for (int lane = 0; lane < 4; ++lane) {
      const float u = uniform_float(bits.v[lane]);
      ASSERT_GE(u, 0.0f);
      ASSERT_LT(u, 1.0f);
      ++counts[static_cast<int>(u * kBins)];
    }
  }
  const double statistic = chi_square_statistic(counts, static_cast<double>(kDraws) / kBins);
  EXPECT_LT(statistic, chi_square_critical(kBins - 1, kChiSquareP));
}

// ---- Box sampler ------------------------------------------------------------------------------

class BoxSamplerTest : public ::testing::Test {
 protected:
  static constexpr int64_t kDraws = 1000000;
  const SampleFloat3 lo_{-3.0f, 0.5f, 10.0f};
  const SampleFloat3 hi_{5.0f, 2.0f, 11.0f};

  // Bin of coordinate v in [lo, hi) split into `bins` equal cells.
  static int bin_of(float v, float lo, float hi, int bins) {
    const double fraction = (static_cast<double>(v) - lo) / (static_cast<double>(hi) - lo);
    const int bin = static_cast<int>(fraction * bins);
    return std::min(bin, bins - 1);
  }

  std::vector<SampleFloat3> sample() const {
    const RandomStream stream{0xb0bull, 3u};
    std::vector<SampleFloat3> points;
    points.reserve(kDraws);
    for (int64_t i = 0; i < kDraws; ++i) {
      points.push_back(uniform_in_box(lo_, hi_, stream.draw4(static_cast<uint64_t>(i), 0u)));
    }
    return points;
  }
};

TEST_F(BoxSamplerTest, InsideBoxAndUniformPerAxis) {
  constexpr int kBins = 64;
  std::vector<int64_t> counts_x(kBins, 0), counts_y(kBins, 0), counts_z(kBins, 0);
  for (const SampleFloat3& p : sample()) {
    ASSERT_TRUE(p.x >= lo_.x && p.x < hi_.x) << p.x;
    ASSERT_TRUE(p.y >= lo_.y && p.y < hi_.y) << p.y;
    ASSERT_TRUE(p.z >= lo_.z && p.z < hi_.z) << p.z;
    ++counts_x[bin_of(p.x, lo_.x, hi_.x, kBins)];
    ++counts_y[bin_of(p.y, lo_.y, hi_.y, kBins)];
    ++counts_z[bin_of(p.z, lo_.z, hi_.z, kBins)];
  }
  const double expected = static_cast<double>(kDraws) / kBins;
  const double critical = chi_square_critical(kBins - 1, kChiSquareP);
  EXPECT_LT(chi_square_statistic(counts_x, expected), critical);
  EXPECT_LT(chi_square_statistic(counts_y, expected), critical);
  EXPECT_LT(chi_square_statistic(counts_z, expected), critical);
}

// Per-axis uniformity would not catch correlated axes; 3-D cells do.
TEST_F(BoxSamplerTest, UniformOver8x8x8Cells) {
  constexpr int kSide = 8;
  constexpr int kCells = kSide * kSide * kSide;
  std::vector<int64_t> counts(kCells, 0);
  for (const SampleFloat3& p : sample()) {
    const int ix = bin_of(p.x, lo_.x, hi_.x, kSide);
    const int iy = bin_of(p.y, lo_.y, hi_.y, kSide);
    const int iz = bin_of(p.z, lo_.z, hi_.z, kSide);
    ++counts[(ix * kSide + iy) * kSide + iz];
  }
  const double statistic = chi_square_statistic(counts, static_cast<double>(kDraws) / kCells);
  EXPECT_LT(statistic, chi_square_critical(kCells - 1, kChiSquareP));
}

// ---- Unit-ball sampler --------------------------------------------------------------------------

class BallSamplerTest : public ::testing::Test {
 protected:
  static constexpr int kSamples = 200000;

  struct Sample {
    SampleFloat3 p;
    uint32_t draws_used;
  };

  static std::vector<Sample> sample(const RandomStream& stream) {
    std::vector<Sample> samples(kSamples);
    for (int i = 0; i < kSamples; ++i) {
      samples[i].p =
          uniform_in_unit_ball(stream, static_cast<uint64_t>(i), 0u, &samples[i].draws_used);
    }
    return samples;
  }

  static double norm_sq(const SampleFloat3& p) {
    return static_cast<double>(p.x) * p.x + static_cast<double>(p.y) * p.y +
           static_cast<double>(p.z) * p.z;
  }

  const RandomStream stream_{0xba11ull, 5u};
};

TEST_F(BallSamplerTest, PointsLieInClosedUnitBall) {
  for (const Sample& s : sample(stream_)) {
    // The acceptance test itself, in float as the sampler evaluates it.
    const float radius_sq_f = s.p.x * s.p.x + s.p.y * s.p.y + s.p.z * s.p.z;
    ASSERT_LE(radius_sq_f, 1.0f);
    // In exact-ish arithmetic, float rounding of |p|^2 can admit at most a few ulps past 1.
    ASSERT_LE(norm_sq(s.p), 1.0 + 1e-6);
    ASSERT_GE(s.draws_used, 1u);
    ASSERT_LE(s.draws_used, kBallMaxAttempts);
  }
}

// Uniform in volume means P(|p| <= r) = r^3.
TEST_F(BallSamplerTest, RadialCdfKolmogorovSmirnov) {
  std::vector<double> radii;
  radii.reserve(kSamples);
  for (const Sample& s : sample(stream_)) radii.push_back(std::sqrt(norm_sq(s.p)));
  std::sort(radii.begin(), radii.end());
  const double n = static_cast<double>(radii.size());
  double max_gap = 0.0;
  for (size_t i = 0; i < radii.size(); ++i) {
    const double cdf = std::min(1.0, radii[i] * radii[i] * radii[i]);
    max_gap = std::max(max_gap, std::max(cdf - i / n, (i + 1) / n - cdf));
  }
  EXPECT_LT(max_gap, 1.95 / std::sqrt(n));  // alpha = 0.001
}

TEST_F(BallSamplerTest, CoordinateMeansNearZero) {
  double sum[3] = {0.0, 0.0, 0.0};
  for (const Sample& s : sample(stream_)) {
    sum[0] += s.p.x;
    sum[1] += s.p.y;
    sum[2] += s.p.z;
  }
  // Each coordinate of a uniform unit-ball point has variance E[r^2] / 3 = (3/5) / 3 = 1/5.
  const double standard_error = std::sqrt(0.2 / kSamples);
  for (double total : sum) EXPECT_LT(std::fabs(total / kSamples), 5.0 * standard_error);
}

TEST_F(BallSamplerTest, OctantsBalanced) {
  std::vector<int64_t> counts(8, 0);
  for (const Sample& s : sample(stream_)) {
    ++counts[(s.p.x < 0.0f ? 4 : 0) + (s.p.y < 0.0f ? 2 : 0) + (s.p.z < 0.0f ? 1 : 0)];
  }
  const double statistic = chi_square_statistic(counts, kSamples / 8.0);
  EXPECT_LT(statistic, chi_square_critical(7, kChiSquareP));
}

// Acceptance probability is the volume ratio pi/6, so draws per sample are geometric.
TEST_F(BallSamplerTest, DrawsUsedMatchesAcceptanceRate) {
  const double accept = std::acos(-1.0) / 6.0;  // pi / 6
  double total = 0.0;
  for (const Sample& s : sample(stream_)) total += s.draws_used;
  const double mean = total / kSamples;
  const double standard_error = std::sqrt((1.0 - accept) / (accept * accept) / kSamples);
  EXPECT_NEAR(mean, 1.0 / accept, 5.0 * standard_error);  // ~1.91
}

// The result must be exactly the first accepted cube candidate, taken from the documented draws,
// so a replay from (stream, index, first_draw) alone reproduces it.
TEST_F(BallSamplerTest, FollowsDocumentedDrawSequence) {
  const auto candidate = [&](uint64_t index, uint32_t draw) {
    const Philox4x32Counter bits = stream_.draw4(index, draw);
    return SampleFloat3{uniform_in(-1.0f, 1.0f, bits.v[0]), uniform_in(-1.0f, 1.0f, bits.v[1]),
                        uniform_in(-1.0f, 1.0f, bits.v[2])};
  };
  const auto inside = [](const SampleFloat3& p) {
    return p.x * p.x + p.y * p.y + p.z * p.z <= 1.0f;
  };
  int multi_draw_samples = 0;
  for (uint64_t index = 0; index < 2000; ++index) {
    // Several samples chained from one index: each starts where the previous one stopped.
    uint32_t draw = 7u;
    for (int k = 0; k < 3; ++k) {
      uint32_t used = 0;
      const SampleFloat3 p = uniform_in_unit_ball(stream_, index, draw, &used);
      ASSERT_GE(used, 1u);
      for (uint32_t a = 0; a + 1 < used; ++a) ASSERT_FALSE(inside(candidate(index, draw + a)));
      const SampleFloat3 expected = candidate(index, draw + used - 1);
      ASSERT_TRUE(inside(expected));
      ASSERT_EQ(p.x, expected.x);
      ASSERT_EQ(p.y, expected.y);
      ASSERT_EQ(p.z, expected.z);
      // Same inputs, same point; a null draws_used is allowed.
      const SampleFloat3 again = uniform_in_unit_ball(stream_, index, draw, nullptr);
      ASSERT_EQ(std::make_tuple(again.x, again.y, again.z), std::make_tuple(p.x, p.y, p.z));
      if (used > 1) ++multi_draw_samples;
      draw += used;
    }
  }
  EXPECT_GT(multi_draw_samples, 0);
}

}  // namespace
}  // namespace aerobatch
