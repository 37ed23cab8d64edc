// The depth sensor model: Irwin-Hall normals, distance-dependent noise, dropout, quantisation and
// range clipping, measured on a fronto-parallel plane whose true depth is the same for every pixel
// (the half space x >= 2 seen from x = -2 and x = 0 along +x: 4 m and 2 m), over 1e5 pixels per
// configuration, on every backend. Statistical bounds are 4 standard errors (false alarm about
// 6e-5 per check) or the 5% the issue asks for on the standard deviation (the standard error of a
// std estimate from 1e5 samples is 0.22%).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "envs/sensors/camera_pose.h"
#include "envs/sensors/depth_camera.h"
#include "host/buffer.h"
#include "kernels/render/depth_noise.h"
#include "tests/support/analytic_scenes.h"
#include "tests/support/backends.h"

namespace aerobatch {
namespace {

using testing::AnalyticShape;

constexpr int kW = 400, kH = 250;  // 1e5 pixels per env
constexpr int64_t kPixels = int64_t(kW) * kH;

struct PlaneScene {
  testing::GridFrame grid;
  std::vector<float> field, poses;
};

// Env 0 sees the wall at 4 m, env 1 at 2 m; a 60 degree field of view keeps every ray inside the
// grid until it meets the wall.
PlaneScene plane_scene() {
  PlaneScene s;
  s.grid.nx = 64;
  s.grid.ny = 60;
  s.grid.nz = 56;
  s.grid.resolution_m = 0.1;
  s.grid.origin_m = {-3.125, -2.875, -2.75};
  const AnalyticShape wall = AnalyticShape::half_space({-1.0, 0.0, 0.0}, -2.0);  // x >= 2 solid
  for (float x : {-2.0f, 0.0f}) {
    const std::vector<float> f = testing::sample_at_centres(wall, s.grid);
    s.field.insert(s.field.end(), f.begin(), f.end());
    const std::array<float, 7> p =
        pose_looking_at(make_vec3(x, 0.0f, 0.0f), make_vec3(x + 1.0f, 0.0f, 0.0f));
    s.poses.insert(s.poses.end(), p.begin(), p.end());
  }
  return s;
}

struct Out {
  std::vector<float> depth;
  std::vector<uint8_t> status;
};

Out render(Backend b, const PlaneScene& s, const DepthNoiseParams& noise, uint32_t frame = 0,
           float max_range_m = 20.0f) {
  DepthRenderConfig c = single_camera_config(pinhole_from_hfov(kW, kH, 60.0), 0.0f, max_range_m);
  c.noise = noise;
  const Buffer<float> field = buffer_from_host(b, s.field), poses = buffer_from_host(b, s.poses);
  Buffer<float> depth(b, 2 * kPixels);
  Buffer<uint8_t> status(b, 2 * kPixels);
  depth.fill_bytes(0xFF);
  EsdfBatchView v;
  v.distance_m = field.data();
  v.n_envs = 2;
  v.shape = GridShape{s.grid.nx, s.grid.ny, s.grid.nz};
  v.resolution_m = float(s.grid.resolution_m);
  v.origin_m =
      make_vec3(float(s.grid.origin_m.x), float(s.grid.origin_m.y), float(s.grid.origin_m.z));
  render_depth(b, v, poses.data(), c, 0, frame, DepthOutputs{depth.data(), status.data(), nullptr});
  return {depth.to_host(), status.to_host()};
}

struct Moments {
  double mean = 0, std = 0;
  int64_t n = 0;
};

// Of noisy - clean over env e's valid pixels.
Moments error_moments(const Out& noisy, const Out& clean, int e) {
  Moments m;
  double sum = 0, sum2 = 0;
  for (int64_t i = e * kPixels; i < (e + 1) * kPixels; ++i) {
    if (noisy.status[size_t(i)] != kDepthValid) continue;
    const double d = double(noisy.depth[size_t(i)]) - clean.depth[size_t(i)];
    sum += d;
    sum2 += d * d;
    ++m.n;
  }
  m.mean = sum / double(m.n);
  m.std = std::sqrt(sum2 / double(m.n) - m.mean * m.mean);
  return m;
}

TEST(RenderNoise, IrwinHallNormalHasUnitVarianceBoundedSupportAndIsExact) {
  const RandomStream s{12345, 0xABCDu};
  const int n = 1000000;
  double sum = 0, sum2 = 0, sum4 = 0, lo = 0, hi = 0;
  for (int i = 0; i < n; ++i) {
    const float z = irwin_hall_normal(s.draw4(uint64_t(i), 0), s.draw4(uint64_t(i), 1));
    // a multiple of 2^-17: the sum is exact
    const double scaled = double(z) * 131072.0;
    ASSERT_EQ(scaled, std::floor(scaled)) << i;
    sum += z;
    sum2 += double(z) * z;
    sum4 += double(z) * z * z * z;
    lo = std::min(lo, double(z));
    hi = std::max(hi, double(z));
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 4.0 / std::sqrt(double(n)));
  EXPECT_NEAR(var, 1.0, 4.0 * std::sqrt(2.0 / n));
  EXPECT_GE(lo, -6.0);
  EXPECT_LE(hi, 6.0);
  EXPECT_NEAR(sum4 / n, 2.9, 0.05);  // Irwin-Hall(12): kurtosis 3 - 0.1
}

TEST(RenderNoise, TruthIsTheSameForEveryPixelOfTheWall) {
  const PlaneScene s = plane_scene();
  for (Backend b : testing::backends_under_test()) {
    const Out clean = render(b, s, DepthNoiseParams{});
    for (int e = 0; e < 2; ++e)
      for (int64_t i = e * kPixels; i < (e + 1) * kPixels; ++i) {
        ASSERT_EQ(clean.status[size_t(i)], kDepthValid) << i;
        ASSERT_NEAR(clean.depth[size_t(i)], e == 0 ? 4.0 : 2.0, 1e-4) << i;
      }
  }
}

TEST(RenderNoise, StdGrowsAsConfiguredWithDistance) {
  const PlaneScene s = plane_scene();
  struct Case {
    float a, b;
  };
  for (Backend b : testing::backends_under_test()) {
    SCOPED_TRACE(backend_name(b));
    const Out clean = render(b, s, DepthNoiseParams{});
    for (const Case c : {Case{0.05f, 0.0f}, Case{0.0f, 0.005f}, Case{0.01f, 0.002f}}) {
      DepthNoiseParams p;
      p.sigma_at_zero_m = c.a;
      p.sigma_growth_per_m = c.b;
      p.seed = 42;
      const Out noisy = render(b, s, p);
      for (int e = 0; e < 2; ++e) {
        const double d = e == 0 ? 4.0 : 2.0, sigma = c.a + c.b * d * d;
        const Moments m = error_moments(noisy, clean, e);
        ASSERT_EQ(m.n, kPixels);
        EXPECT_NEAR(m.mean, 0.0, 4.0 * sigma / std::sqrt(double(m.n)))
            << "a " << c.a << " b " << c.b << " d " << d;
        EXPECT_NEAR(m.std, sigma, 0.05 * sigma) << "a " << c.a << " b " << c.b << " d " << d;
      }
    }
  }
}

TEST(RenderNoise, DropoutRateMatchesItsProbability) {
  const PlaneScene s = plane_scene();
  for (Backend b : testing::backends_under_test()) {
    for (float prob : {0.0f, 0.1f, 0.5f, 1.0f}) {
      DepthNoiseParams p;
      p.dropout_probability = prob;
      p.seed = 7;
      const Out r = render(b, s, p);
      int64_t dropped = 0;
      for (size_t i = 0; i < r.status.size(); ++i) {
        ASSERT_TRUE(r.status[i] == kDepthValid || r.status[i] == kDepthDropout) << i;
        ASSERT_EQ(r.status[i] == kDepthDropout, r.depth[i] == kDepthNoReturn) << i;
        dropped += r.status[i] == kDepthDropout;
      }
      const double n = double(r.status.size()), rate = double(dropped) / n;
      const double se = std::sqrt(double(prob) * (1.0 - prob) / n);
      EXPECT_NEAR(rate, prob, 4.0 * se + 1e-12) << backend_name(b) << " p " << prob;
    }
  }
}

TEST(RenderNoise, QuantisationGivesExactMultiplesOfTheStep) {
  const PlaneScene s = plane_scene();
  for (Backend b : testing::backends_under_test()) {
    const Out clean = render(b, s, DepthNoiseParams{});
    for (bool with_noise : {false, true}) {
      DepthNoiseParams p;
      p.quantisation_step_m = 0.05f;
      if (with_noise) p.sigma_at_zero_m = 0.1f;
      p.seed = 3;
      const Out r = render(b, s, p);
      int64_t distinct_levels = 0;
      float last = -1.0f;
      for (size_t i = 0; i < r.depth.size(); ++i) {
        ASSERT_EQ(r.status[i], kDepthValid);
        const float v = r.depth[i];
        const float k = std::floor(v / 0.05f + 0.5f);
        ASSERT_EQ(v, k * 0.05f) << "not a multiple of the step: " << v;
        if (!with_noise) {
          ASSERT_LE(std::fabs(double(v) - clean.depth[i]), 0.025 + 1e-6) << i;
        }
        distinct_levels += v != last;
        last = v;
      }
      if (!with_noise) {
        EXPECT_EQ(r.depth[0], 4.0f);  // 4.0 is 80 steps of 0.05 (in float)
      }
      if (with_noise) {
        EXPECT_GT(distinct_levels, 1000);
      }
    }
  }
}

TEST(RenderNoise, ReadingsBeyondMaxRangeAfterNoiseAreNoReturn) {
  const PlaneScene s = plane_scene();
  for (Backend b : testing::backends_under_test()) {
    DepthNoiseParams p;
    p.sigma_at_zero_m = 0.042f;
    p.seed = 11;
    const Out r = render(b, s, p, 0, 4.03f);  // the 4 m wall: out of range where z > 0.714
    int64_t out = 0;
    for (int64_t i = 0; i < kPixels; ++i) {
      out += r.status[size_t(i)] == kDepthOutOfRange;
      if (r.status[size_t(i)] == kDepthValid) {
        ASSERT_LE(r.depth[size_t(i)], 4.03f);
      }
    }
    const double expect = 0.5 * std::erfc((0.03 / 0.042) / std::sqrt(2.0));
    const double rate = double(out) / kPixels, se = std::sqrt(expect * (1 - expect) / kPixels);
    // 4 standard errors, plus 2e-3 for Irwin-Hall's CDF against the Gaussian's
    EXPECT_NEAR(rate, expect, 4.0 * se + 2e-3) << backend_name(b);
  }
}

TEST(RenderNoise, SeededReproducibleAndIndependentAcrossFramesSeedsAndPixels) {
  const PlaneScene s = plane_scene();
  for (Backend b : testing::backends_under_test()) {
    SCOPED_TRACE(backend_name(b));
    DepthNoiseParams p;
    p.sigma_at_zero_m = 0.05f;
    p.seed = 99;
    const Out clean = render(b, s, DepthNoiseParams{});
    const Out a = render(b, s, p, 4), again = render(b, s, p, 4), next = render(b, s, p, 5);
    DepthNoiseParams q = p;
    q.seed = 100;
    const Out other_seed = render(b, s, q, 4);
    ASSERT_EQ(std::memcmp(a.depth.data(), again.depth.data(), a.depth.size() * 4), 0);
    // errors of two frames, of two seeds, and of neighbouring pixels are uncorrelated
    const auto correlation = [&](const Out& x, const Out& y, int64_t shift) {
      double sxy = 0, sxx = 0, syy = 0;
      int64_t n = 0;
      for (int64_t i = 0; i + shift < kPixels; ++i) {
        const double ex = double(x.depth[size_t(i)]) - clean.depth[size_t(i)];
        const double ey = double(y.depth[size_t(i + shift)]) - clean.depth[size_t(i + shift)];
        sxy += ex * ey;
        sxx += ex * ex;
        syy += ey * ey;
        ++n;
      }
      return std::pair<double, int64_t>(sxy / std::sqrt(sxx * syy), n);
    };
    for (const auto& [r, n] : {correlation(a, next, 0), correlation(a, other_seed, 0),
                               correlation(a, a, 1), correlation(a, a, kW)}) {
      EXPECT_LT(std::fabs(r), 4.0 / std::sqrt(double(n)));
    }
    // env 1 shares nothing with env 0 either (different env key)
    double differs = 0;
    for (int64_t i = 0; i < kPixels; ++i)
      differs += (a.depth[size_t(i)] - 4.0f) != (a.depth[size_t(kPixels + i)] - 2.0f);
    EXPECT_GT(differs, 0.99 * kPixels);
  }
}

}  // namespace
}  // namespace aerobatch
