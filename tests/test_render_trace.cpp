// The render kernels' building blocks, called directly on the host:
//  * EsdfEnvField (the renderer's sampler) equals sample_distance of kernels/esdf/trilinear.h bit
//    for bit, inside the grid and outside it, with each way of forming grid coordinates; and
//    trilinear.h's locate equals the plain form of its rule;
//  * kInvSqrt3 does not exceed 1 / sqrt(3), nor inv_l1_lipschitz(d) 1 / |d|_1, so a stride never
//    exceeds the gradient bound;
//  * clip_ray_to_box against a double-precision slab reference;
//  * the 8-bit cell bounds never exceed the interpolant (trilinear.h's, not the renderer's) at any
//    point of their cell, and are tight to two quanta;
//  * the crossing solved inside a cell (kernels/trace/cell_crossing.h) against a dense double
//    march of the trilinear blend;
//  * sphere_trace on real (random-occupancy) ESDFs, exact, bounded and bounded with the cells
//    that touch an obstacle solved, never passes the
//    interpolant's first zero crossing (a dense double-precision march of an independent
//    interpolant is the reference), finds it to within the refinement's bracket, reports a start
//    inside an obstacle, and stops within its step budget;
//  * rigid transforms (rotation matrices orthonormal for unnormalised quaternions, composition),
//    the pinhole directions and pose_looking_at.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <utility>
#include <vector>

#include "envs/cell_bound.h"
#include "envs/esdf.h"
#include "envs/sensors/camera_pose.h"
#include "host/buffer.h"
#include "host/error.h"
#include "kernels/esdf/trilinear.h"
#include "kernels/render/pinhole.h"
#include "kernels/render/rigid_transform.h"
#include "kernels/trace/cell_bound.h"
#include "kernels/trace/cell_crossing.h"
#include "kernels/trace/esdf_field.h"
#include "kernels/trace/ray_box.h"
#include "kernels/trace/sphere_trace.h"
#include "tests/support/analytic_scenes.h"

namespace aerobatch {
namespace {

using testing::Vec3d;

Vec3d to_d(Vec3 v) { return {v.x, v.y, v.z}; }

struct RandomWorld {
  GridShape shape{33, 27, 19};
  float resolution_m = 0.25f;
  Vec3 origin_m = make_vec3(-2.0f, 0.5f, -1.25f);
  std::vector<float> field;  // n_envs fields
  int64_t n_envs = 2;

  EsdfBatchView view() const {
    EsdfBatchView v;
    v.distance_m = field.data();
    v.n_envs = n_envs;
    v.shape = shape;
    v.resolution_m = resolution_m;
    v.origin_m = origin_m;
    return v;
  }
  testing::GridFrame frame() const {
    return {shape.nx, shape.ny, shape.nz, double(resolution_m), to_d(origin_m)};
  }
};

// Random blobs of occupancy through the library's own signed EDT (the ESDF the renderer sees).
RandomWorld random_world(double density, uint32_t seed) {
  RandomWorld w;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<uint8_t> occ(size_t(w.n_envs * w.shape.voxels()));
  for (auto& o : occ) o = u(rng) < density ? 1 : 0;
  Buffer<uint8_t> d_occ = buffer_from_host(Backend::kCpu, occ);
  Buffer<float> d_esdf(Backend::kCpu, int64_t(occ.size()));
  signed_edt(Backend::kCpu, d_occ.data(), d_esdf.data(), w.n_envs, w.shape, w.resolution_m);
  w.field = d_esdf.to_host();
  return w;
}

TEST(RenderTrace, StrideBoundsNeverExceedTheGradientBounds) {
  EXPECT_LE(double(kInvSqrt3), 1.0 / std::sqrt(3.0));
  EXPECT_GT(double(kInvSqrt3), 1.0 / std::sqrt(3.0) - 1e-7);
  // the per-ray bound: never above 1 / |d|_1 (in double), within 1e-6 of it
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 100000; ++i) {
    const Vec3 d = make_vec3(u(rng), u(rng), i % 3 == 0 ? 0.0f : u(rng));
    const double l1 = std::fabs(double(d.x)) + std::fabs(double(d.y)) + std::fabs(double(d.z));
    if (!(l1 > 1e-3)) continue;
    const double got = inv_l1_lipschitz(d);
    ASSERT_LE(got, 1.0 / l1) << i;
    ASSERT_GT(got, (1.0 - 1e-6) / l1) << i;
  }
  EXPECT_LE(double(inv_l1_lipschitz(make_vec3(0.0f, 1.0f, 0.0f))), 1.0);
  EXPECT_GT(double(inv_l1_lipschitz(make_vec3(0.0f, 1.0f, 0.0f))), 0.999999);
}

TEST(RenderTrace, EsdfFieldEqualsTrilinearSampleBitForBit) {
  // power-of-two resolutions take the multiply-by-inverse path, the others divide
  for (float res : {0.25f, 0.5f, 2.0f, 0.3f, 0.1f}) {
    RandomWorld w = random_world(0.08, 5);
    w.resolution_m = res;
    const EsdfBatchView v = w.view();
    EXPECT_EQ(esdf_env_field(v, 0).resolution_pow2, res == 0.25f || res == 0.5f || res == 2.0f);
    std::mt19937 rng(11);
    const Vec3 lo = grid_centres_low_m(v), hi = grid_centres_high_m(v);
    const float m = 8.0f * res;
    std::uniform_real_distribution<float> ux(lo.x - m, hi.x + m), uy(lo.y - m, hi.y + m),
        uz(lo.z - m, hi.z + m);
    int64_t outside = 0;
    const bool pow2 = res == 0.25f || res == 0.5f || res == 2.0f;
    EXPECT_EQ(grid_scale_of(v), pow2 ? GridScale::kMultiply : GridScale::kDivide);
    for (int64_t env = 0; env < w.n_envs; ++env) {
      const EsdfEnvField<> f = esdf_env_field(v, env);
      // the fixed forms the CUDA kernels pick per launch: the division is right for every
      // resolution, the multiply for the powers of two (this grid is wide along x)
      const auto divide = esdf_env_field<PlainLoad, GridForm<GridScale::kDivide, true>>(v, env);
      const auto multiply = esdf_env_field<PlainLoad, GridForm<GridScale::kMultiply, true>>(v, env);
      for (int i = 0; i < 100000; ++i) {
        Vec3 p = make_vec3(ux(rng), uy(rng), uz(rng));
        if (i % 10 == 0) p = lo + make_vec3(float(i % 7), float(i % 5), float(i % 3)) * res;
        const float a = f(p), b = sample_distance(v, env, p), c = divide(p);
        ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0)
            << "env " << env << " point " << p.x << ", " << p.y << ", " << p.z;
        ASSERT_EQ(std::memcmp(&c, &b, sizeof c), 0) << "kDivide, env " << env;
        if (pow2) {
          const float d = multiply(p);
          ASSERT_EQ(std::memcmp(&d, &b, sizeof d), 0) << "kMultiply, env " << env;
        }
        outside +=
            (p.x < lo.x || p.x > hi.x || p.y < lo.y || p.y > hi.y || p.z < lo.z || p.z > hi.z);
      }
    }
    EXPECT_GT(outside, 10000);  // the clamped region was exercised
  }
}

// locate_grid, written for few instructions, against the plain form of its rule (clamp to
// [0, n - 1] with NaN to 0, floor, at most n - 2, the weight 0 for n = 1), at the values where
// the two could part: integers, the ends, signed zeros, NaN, infinities, just below and above.
TEST(RenderTrace, LocateGridEqualsThePlainRule) {
  const auto plain = [](float g, int32_t n) {
    g = g > 0.0f ? g : 0.0f;
    g = g < float(n - 1) ? g : float(n - 1);
    int32_t i0 = int32_t(std::floor(g));
    if (i0 > n - 2) i0 = n - 2 < 0 ? 0 : n - 2;
    const float w = n > 1 ? g - float(i0) : 0.0f;
    return std::make_pair(i0, w);
  };
  std::vector<float> gs = {0.0f, -0.0f, NAN, -NAN, INFINITY, -INFINITY, 1e30f, -1e30f};
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-3.0f, 40.0f);
  for (int i = 0; i < 20000; ++i) gs.push_back(u(rng));
  for (int k = -2; k <= 40; ++k) {
    const float x = float(k);
    gs.insert(gs.end(), {x, std::nextafter(x, -1e9f), std::nextafter(x, 1e9f), x + 0.5f});
  }
  for (int32_t n : {1, 2, 3, 4, 17, 33}) {
    for (float g : gs) {
      const trilinear_detail::Axis a = trilinear_detail::locate_grid(g, n);
      const auto [i0, w] = plain(g, n);
      ASSERT_EQ(a.i0, i0) << "g " << g << " n " << n;
      ASSERT_EQ(std::memcmp(&a.w, &w, sizeof w), 0) << "g " << g << " n " << n;
      ASSERT_EQ(a.i1, n > 1 ? i0 + 1 : 0) << "g " << g << " n " << n;
    }
  }
}

// The one-cell memo of the edge checks answers any sequence of points as the plain field does:
// random walks of steps from 1/100 voxel (mostly the same cell: the memo's path) to several
// voxels (cell changes, faces, the clamped outside), walks across the grid's corners (the same
// base corner outside and inside), and two memos of different envs interleaved.
TEST(RenderTrace, CellMemoFieldEqualsThePlainFieldOnAnySequence) {
  RandomWorld w = random_world(0.08, 5);
  const EsdfBatchView v = w.view();
  ASSERT_GE(v.n_envs, 2);
  const Vec3 lo = grid_centres_low_m(v), hi = grid_centres_high_m(v);
  const float res = v.resolution_m;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> ux(lo.x - 2 * res, hi.x + 2 * res),
      uy(lo.y - 2 * res, hi.y + 2 * res), uz(lo.z - 2 * res, hi.z + 2 * res), u(-1.0f, 1.0f);
  int64_t same_cell = 0, samples = 0;
  for (float step : {0.01f, 0.2f, 1.0f, 4.0f}) {
    const EsdfCellMemoField<> m0{esdf_env_field(v, 0)}, m1{esdf_env_field(v, 1)};
    const EsdfEnvField<> f0 = esdf_env_field(v, 0), f1 = esdf_env_field(v, 1);
    Vec3 p = make_vec3(ux(rng), uy(rng), uz(rng));
    const float* last = nullptr;
    for (int i = 0; i < 50000; ++i) {
      p = p + make_vec3(u(rng), u(rng), u(rng)) * (step * res);
      if (i % 1000 == 0) p = make_vec3(ux(rng), uy(rng), uz(rng));
      // every other restart on a corner of the grid, low or high: the walk crosses between the
      // clamped outside and the first cell in, which share their base corner
      if (i % 2000 == 500)
        p = (i % 4000 == 500 ? lo : hi) + make_vec3(u(rng), u(rng), u(rng)) * (0.1f * res);
      const bool second = i % 7 == 3;
      const float a = second ? m1(p) : m0(p), b = second ? f1(p) : f0(p);
      ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << "step " << step << " sample " << i;
      const float* c = f0.cell(p).c000;
      same_cell += !second && c == last;
      if (!second) last = c;
      ++samples;
    }
  }
  EXPECT_GT(same_cell, samples / 5);  // the memo's path was taken often
}

TEST(RenderTrace, ClipRayToBoxMatchesDoubleSlabs) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  const Vec3 lo = make_vec3(-1.0f, -0.5f, 0.0f), hi = make_vec3(1.0f, 2.0f, 0.75f);
  int64_t hits = 0;
  for (int i = 0; i < 20000; ++i) {
    const Vec3 o = make_vec3(u(rng), u(rng), u(rng));
    Vec3 d = make_vec3(u(rng), u(rng), u(rng));
    if (i % 4 == 0) d.x = 0.0f;  // exact zero components take the no-division branch
    if (i % 8 == 0) d.z = 0.0f;
    const float n = norm(d);
    if (!(n > 0.0f)) continue;
    d = d * (1.0f / n);
    float t0 = -1.0f, t1 = -1.0f;
    const bool got = clip_ray_to_box(o, d, lo, hi, 10.0f, &t0, &t1);
    double r0 = 0.0, r1 = 0.0;
    const bool want = testing::ray_box_span(to_d(o), to_d(d), to_d(lo), to_d(hi), 10.0, &r0, &r1);
    if (want && r1 - r0 > 1e-4) {
      ASSERT_TRUE(got) << i;
      EXPECT_NEAR(t0, r0, 1e-5 * (1.0 + r0)) << i;
      EXPECT_NEAR(t1, r1, 1e-5 * (1.0 + r1)) << i;
      ++hits;
    } else if (!want) {
      // a span that does not exist in double may exist in float only by a rounding hair
      if (got) {
        EXPECT_LE(t1 - t0, 1e-5f) << i;
      }
    }
    if (got && o.x >= lo.x && o.x <= hi.x && o.y >= lo.y && o.y <= hi.y && o.z >= lo.z &&
        o.z <= hi.z) {
      EXPECT_EQ(t0, 0.0f) << "an origin inside the box starts at exactly 0";
    }
  }
  EXPECT_GT(hits, 1000);
}

SphereTraceParams trace_params(float res) {
  SphereTraceParams p;
  p.hit_threshold_m = res / 128.0f;
  p.probe_m = res / 8.0f;
  p.max_steps = 256;
  p.refine_steps = 6;
  return p;
}

// Random rays from free points of random worlds: the trace never goes past the first point where
// the (double) interpolant reads below -1e-5 m, and matches its first zero crossing; with the
// uniform 1 / sqrt(3) stride and with the renderer's per-ray 1 / |d|_1 stride.
TEST(RenderTrace, CellBoundsNeverExceedTheInterpolantInTheirCell) {
  int64_t points = 0, cells = 0, saturated = 0;
  for (double density : {0.0, 0.02, 0.3, 1.0}) {
    const RandomWorld w = random_world(density, uint32_t(1000 * density) + 7);
    const EsdfBatchView v = w.view();
    for (float quantum_voxels : {1.0f / 16.0f, 1.0f / 256.0f, 1.0f}) {
      const CellBounds bounds(Backend::kCpu, v, quantum_voxels);
      const std::vector<uint8_t> code = bounds.codes().to_host();
      ASSERT_EQ(int64_t(code.size()), v.n_envs * v.shape.voxels());
      const double q = bounds.quantum_m();
      std::mt19937 rng(uint32_t(quantum_voxels * 4096));
      std::uniform_real_distribution<float> u(0.0f, 1.0f);
      const GridShape s = v.shape;
      for (int64_t env = 0; env < v.n_envs; ++env)
        for (int32_t k = 0; k < s.nz; ++k)
          for (int32_t j = 0; j < s.ny; ++j)
            for (int32_t i = 0; i < s.nx; ++i) {
              const uint8_t c = code[size_t(env * s.voxels() + s.index(i, j, k))];
              const float bound = float(c) * bounds.quantum_m();
              // the cell's corners, clamped as the interpolant clamps them
              double lo = 1e30;
              const float* f = w.field.data() + env * s.voxels();
              for (int dz = 0; dz < 2; ++dz)
                for (int dy = 0; dy < 2; ++dy)
                  for (int dx = 0; dx < 2; ++dx)
                    lo = std::min(
                        lo, double(f[s.index(std::min(i + dx, s.nx - 1), std::min(j + dy, s.ny - 1),
                                             std::min(k + dz, s.nz - 1))]));
              ++cells;
              if (c == kCellBoundMaxCode) {
                ++saturated;
              } else if (lo > 0.0) {
                ASSERT_GT(double(c) * q + 2.0 * q, lo) << "a loose code at " << i << " " << j;
              }
              // code 0 claims nothing (the march reads the field there); no point reads the
              // cells of the last row, column or plane
              if (c == 0 || i == s.nx - 1 || j == s.ny - 1 || k == s.nz - 1) continue;
              // points of the cell (its corners and faces included) through trilinear.h
              for (int n = 0; n < 12; ++n) {
                float fx = u(rng), fy = u(rng), fz = u(rng);
                if (n < 8) fx = float(n & 1), fy = float((n >> 1) & 1), fz = float((n >> 2) & 1);
                const Vec3 p = v.origin_m + make_vec3(float(i) + fx, float(j) + fy, float(k) + fz) *
                                                v.resolution_m;
                // a point on the far face may belong to the next cell: test only its own
                const EsdfCell cell = esdf_env_field(v, env).cell(p);
                if (cell.c000 != v.env(env) + s.index(i, j, k)) continue;
                ASSERT_LE(bound, sample_distance(v, env, p))
                    << "density " << density << " cell " << i << " " << j << " " << k;
                ++points;
              }
            }
    }
  }
  std::printf("cells %lld (%lld saturated), points %lld\n", static_cast<long long>(cells),
              static_cast<long long>(saturated), static_cast<long long>(points));
  EXPECT_GT(points, 100000);
  // all-free and all-occupied worlds read the cap everywhere: saturated, or 0
  const float corners[8] = {0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 0.5f};
  EXPECT_EQ(cell_bound_code(corners, 0.125f), 3);  // 4 quanta exactly: one guarded step down
  const float negative[8] = {-0.1f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f};
  EXPECT_EQ(cell_bound_code(negative, 0.125f), 0);
  const float nan_corner[8] = {NAN, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f};
  EXPECT_EQ(cell_bound_code(nan_corner, 0.125f), 0);
  EXPECT_THROW(CellBounds(Backend::kCpu, random_world(0.1, 3).view(), 0.0f), InputError);
  EXPECT_THROW(CellBounds(Backend::kCpu, random_world(0.1, 3).view(), 1.5f), InputError);
}

// The crossing solved inside one cell against a dense double march of the trilinear blend (the
// definition, not the cubic's coefficients): found exactly when the blend falls to <= 0 on the
// segment, away from tangency, and then at its first crossing.
TEST(RenderTrace, CellCrossingIsTheBlendsFirstZeroCrossing) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> u(0.0f, 1.0f), corner(-1.0f, 1.0f), dirs(-1.0f, 1.0f);
  int64_t found = 0, checked = 0, tangent = 0;
  for (int i = 0; i < 100000; ++i) {
    float c[8];
    for (float& x : c) x = corner(rng);
    // start on a face or inside, heading anywhere; the segment runs to the cell's exit
    const double u0 = u(rng), v0 = u(rng), w0 = u(rng);
    double d[3] = {dirs(rng), dirs(rng), dirs(rng)};
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (n < 0.1) continue;
    for (double& x : d) x /= n;
    const double p0[3] = {u0, v0, w0};
    double h = 1e30;
    for (int a = 0; a < 3; ++a) {
      if (d[a] > 0) h = std::min(h, (1.0 - p0[a]) / d[a]);
      if (d[a] < 0) h = std::min(h, -p0[a] / d[a]);
    }
    const auto blend = [&](double s) {
      const double x = u0 + d[0] * s, y = v0 + d[1] * s, z = w0 + d[2] * s;
      const double c00 = c[0] + (c[1] - c[0]) * x, c10 = c[2] + (c[3] - c[2]) * x;
      const double c01 = c[4] + (c[5] - c[4]) * x, c11 = c[6] + (c[7] - c[6]) * x;
      const double c0 = c00 + (c10 - c00) * y, c1 = c01 + (c11 - c01) * y;
      return c0 + (c1 - c0) * z;
    };
    if (!(blend(0.0) > 1e-5)) continue;  // starts on or inside the surface: not this check
    // the dense reference: the first s with blend <= 0, bisected; the smallest value on the way
    const int steps = 4000;
    double ref = -1.0, min_value = 1e30;
    for (int k = 1; k <= steps && ref < 0.0; ++k) {
      const double s = h * k / steps, v = blend(s);
      min_value = std::min(min_value, v);
      if (v <= 0.0) {
        double a = h * (k - 1) / steps, b = s;
        for (int it = 0; it < 60; ++it) (blend(0.5 * (a + b)) > 0.0 ? a : b) = 0.5 * (a + b);
        ref = b;
      }
    }
    const CellCrossing x = first_crossing_in_cell(c, float(u0), float(v0), float(w0), float(d[0]),
                                                  float(d[1]), float(d[2]), float(h));
    if (std::fabs(min_value) < 1e-4) {  // grazing: either answer is within rounding
      ++tangent;
      continue;
    }
    ++checked;
    ASSERT_EQ(x.found, ref >= 0.0) << "case " << i << ", min " << min_value;
    if (x.found) {
      ++found;
      ASSERT_NEAR(x.s, ref, 2e-5 + h / steps) << "case " << i;
    }
  }
  std::printf("cells %lld (%lld with a crossing), %lld grazing skipped\n",
              static_cast<long long>(checked), static_cast<long long>(found),
              static_cast<long long>(tangent));
  EXPECT_GT(found, 1000);
  EXPECT_GT(checked - found, 1000);
}

// The stride a bound makes first runs to the cell's exit: never past it (in double), and not
// much short of it.
TEST(RenderTrace, CellExitNeverOvershootsTheCell) {
  const RandomWorld w = random_world(0.05, 11);
  const EsdfBatchView v = w.view();
  const CellBounds bounds(Backend::kCpu, v, 1.0f / 16.0f);
  const EsdfBoundedField<> f(esdf_env_field(v, 0), bounds.view().env(0, v.shape),
                             bounds.quantum_m());
  const Vec3 lo = grid_centres_low_m(v), hi = grid_centres_high_m(v);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> ux(lo.x, hi.x), uy(lo.y, hi.y), uz(lo.z, hi.z),
      un(-1.0f, 1.0f);
  const double res = v.resolution_m;
  for (int i = 0; i < 200000; ++i) {
    const Vec3 p = make_vec3(ux(rng), uy(rng), uz(rng));
    Vec3 d = make_vec3(un(rng), un(rng), i % 7 == 0 ? 0.0f : un(rng));  // some with dz = 0
    if (!(norm(d) > 0.1f)) continue;
    d = d * (1.0f / norm(d));
    const EsdfCell k = f.exact.field.cell(p);
    const float e = f.cell_exit_m(k, make_vec3(1.0f / d.x, 1.0f / d.y, 1.0f / d.z));
    ASSERT_GE(e, 0.0f);
    // the cell's box in metres, from its base corner's index
    const int64_t base = k.c000 - v.env(0);
    const int64_t ci = base % v.shape.nx, cj = (base / v.shape.nx) % v.shape.ny,
                  ck = base / (int64_t(v.shape.nx) * v.shape.ny);
    const double box_lo[3] = {v.origin_m.x + ci * res, v.origin_m.y + cj * res,
                              v.origin_m.z + ck * res};
    const double pd[3] = {p.x, p.y, p.z}, dd[3] = {d.x, d.y, d.z};
    double exit = 1e30;
    for (int a = 0; a < 3; ++a) {
      if (dd[a] > 0) exit = std::min(exit, (box_lo[a] + res - pd[a]) / dd[a]);
      if (dd[a] < 0) exit = std::min(exit, (box_lo[a] - pd[a]) / dd[a]);
    }
    exit = std::max(exit, 0.0);
    ASSERT_LE(double(e), exit + 1e-6) << "past the cell's exit, point " << i;
    ASSERT_GE(double(e), exit * 0.9999 - 1e-6) << "well short of the exit, point " << i;
  }
}

TEST(RenderTrace, NeverPassesTheFirstZeroCrossingOnRandomEsdfs) {
  const float kDeep = 1e-5f;
  int64_t rays = 0, hits = 0, exact = 0, threshold_hits = 0, max_steps = 0, bound_steps = 0;
  for (int mode : {0, 1, 2})  // exact; bounded; bounded, solving in cells that touch an obstacle
    for (bool per_ray : {false, true})
      for (double density : {0.01, 0.05, 0.2}) {
        const RandomWorld w = random_world(density, uint32_t(100 * density) + 1);
        const EsdfBatchView v = w.view();
        const testing::GridFrame g = w.frame();
        SphereTraceParams p = trace_params(w.resolution_m);
        p.bound_switch_m = 0.25f * w.resolution_m;
        const bool bounded = mode > 0;
        const CellBounds bounds(Backend::kCpu, v, 1.0f / 16.0f);
        const double tol = p.probe_m / 64.0 + 2e-5;  // the last bracket, plus float evaluation
        const Vec3 lo = grid_centres_low_m(v), hi = grid_centres_high_m(v);
        std::mt19937 rng(uint32_t(density * 1000));
        std::uniform_real_distribution<float> ux(lo.x, hi.x), uy(lo.y, hi.y), uz(lo.z, hi.z),
            un(-1.0f, 1.0f);
        for (int64_t env = 0; env < w.n_envs; ++env) {
          const EsdfEnvField<> f = esdf_env_field(v, env);
          const float* field = w.field.data() + env * w.shape.voxels();
          for (int i = 0; i < 20000; ++i) {
            const Vec3 o = make_vec3(ux(rng), uy(rng), uz(rng));
            Vec3 d = make_vec3(un(rng), un(rng), un(rng));
            if (!(norm(d) > 0.1f)) continue;
            d = d * (1.0f / norm(d));
            float t_begin = 0.0f, t_end = 0.0f;
            ASSERT_TRUE(clip_ray_to_box(o, d, lo, hi, 30.0f, &t_begin, &t_end));
            SphereTraceParams pr = p;
            if (per_ray) pr.inv_lipschitz = inv_l1_lipschitz(d);
            const uint8_t* codes = bounds.view().env(env, v.shape);
            const TraceResult r =
                mode == 2 ? sphere_trace(EsdfBoundedField<PlainLoad, PlainByteLoad, true>(
                                             f, codes, bounds.quantum_m()),
                                         o, d, t_begin, t_end, pr)
                : bounded ? sphere_trace(EsdfBoundedField<>(f, codes, bounds.quantum_m()), o, d,
                                         t_begin, t_end, pr)
                          : sphere_trace(f, o, d, t_begin, t_end, pr);
            const testing::DenseMarch ref = testing::dense_march(
                field, g, to_d(o), to_d(d), t_begin, t_end, w.resolution_m / 16.0, kDeep);
            ++rays;
            ASSERT_LE(r.samples + r.bound_samples, p.max_steps + 3 + p.refine_steps);
            if (!bounded) {
              ASSERT_EQ(r.bound_samples, 0);
            }
            bound_steps += r.bound_samples;
            if (r.status == TraceStatus::kStartInside) {
              EXPECT_LE(ref.value_at_start, 1e-5) << "inside, but the reference reads free";
              continue;
            }
            ASSERT_GT(ref.value_at_start, -1e-5) << "free start, reference inside";
            if (r.status == TraceStatus::kMaxSteps) {
              ++max_steps;
              continue;
            }
            const double t_stop = r.status == TraceStatus::kHit ? r.t_m : t_end;
            if (ref.t_deep >= 0.0) {
              ASSERT_LE(t_stop, ref.t_deep + tol)
                  << "passed the first crossing: density " << density << " ray " << i;
            }
            if (r.status == TraceStatus::kMiss) {
              EXPECT_TRUE(ref.t_zero < 0.0 || ref.t_zero > t_end - tol || ref.t_deep < 0.0)
                  << "missed a crossing at " << ref.t_zero << ", ray " << i;
              continue;
            }
            ++hits;
            if (ref.t_zero >= 0.0 && std::fabs(r.t_m - ref.t_zero) <= tol) {
              ++exact;
            } else {
              // a threshold hit: short of the crossing, the interpolant within the threshold
              // there. The solved march has none: its hits off the reference's crossing are
              // touches of the surface the reference's h / 16 steps stepped over, and read zero
              const double at_hit =
                  testing::trilinear_reference(field, g, to_d(o) + to_d(d) * r.t_m);
              EXPECT_LT(at_hit, p.hit_threshold_m + 1e-5) << "ray " << i;
              EXPECT_GT(at_hit, -1e-5) << "ray " << i;
              if (mode == 2) {
                EXPECT_LT(std::fabs(at_hit), 2e-5) << "a solved hit off the surface, ray " << i;
              }
              ++threshold_hits;
            }
          }
        }
      }
  std::printf(
      "rays %lld, hits %lld: on the crossing %lld, threshold hits %lld, max steps %lld; bound "
      "steps %lld\n",
      static_cast<long long>(rays), static_cast<long long>(hits), static_cast<long long>(exact),
      static_cast<long long>(threshold_hits), static_cast<long long>(max_steps),
      static_cast<long long>(bound_steps));
  EXPECT_GT(bound_steps, rays / 4);  // the bounded half marched on its bounds
  // isolated voxels are a stress case: small blobs make near misses within the threshold common
  EXPECT_GT(hits, rays / 4);
  EXPECT_GT(exact, hits * 90 / 100);
  EXPECT_LT(max_steps, rays / 1000 + 1);
}

// An exact analytic field (a sphere's signed distance, Lipschitz 1 <= sqrt(3)) through the same
// generic trace: hits within the refinement bracket of the closed form away from grazing, a start
// inside is reported, an unreachable surface is a miss, and a budget of 1 step stops the march.
struct SphereSdf {
  Vec3 c;
  float r;
  AB_HD float operator()(Vec3 p) const { return norm(p - c) - r; }
};

TEST(RenderTrace, AnalyticSphereFieldThroughTheGenericTrace) {
  const SphereSdf s{make_vec3(0.0f, 0.0f, 0.0f), 1.0f};
  SphereTraceParams p = trace_params(0.1f);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const testing::AnalyticShape ref = testing::AnalyticShape::sphere({0, 0, 0}, 1.0);
  int64_t checked = 0;
  for (int i = 0; i < 20000; ++i) {
    const Vec3 o = make_vec3(3.0f, u(rng), u(rng));
    Vec3 d = make_vec3(-1.0f, 0.3f * u(rng), 0.3f * u(rng));
    d = d * (1.0f / norm(d));
    const TraceResult r = sphere_trace(s, o, d, 0.0f, 10.0f, p);
    const double t_ref = ref.ray_entry(to_d(o), to_d(d));
    if (t_ref < 0.0) {
      if (r.status == TraceStatus::kHit) {  // only a grazing threshold hit
        EXPECT_LT(s(o + d * r.t_m), p.hit_threshold_m + 1e-6f);
      }
      continue;
    }
    ASSERT_EQ(r.status, TraceStatus::kHit) << i;
    const Vec3d hit = to_d(o) + to_d(d) * t_ref;
    const double cos_incidence = -dot(ref.surface_normal(hit), to_d(d));
    // float evaluation of the field (~1e-7 m) moves the crossing by that over the slope
    EXPECT_LE(r.t_m, t_ref + 1e-5 + 1e-6 / std::max(cos_incidence, 1e-3)) << i;
    if (cos_incidence > 0.2) {
      EXPECT_NEAR(r.t_m, t_ref, 2e-5 / cos_incidence) << i;
      ++checked;
    }
  }
  EXPECT_GT(checked, 10000);
  const TraceResult inside =
      sphere_trace(s, make_vec3(0.5f, 0.0f, 0.0f), make_vec3(1, 0, 0), 0.0f, 10.0f, p);
  EXPECT_EQ(inside.status, TraceStatus::kStartInside);
  EXPECT_EQ(inside.t_m, 0.0f);
  EXPECT_EQ(inside.samples, 1);
  const TraceResult short_range =
      sphere_trace(s, make_vec3(3.0f, 0.0f, 0.0f), make_vec3(-1, 0, 0), 0.0f, 1.5f, p);
  EXPECT_EQ(short_range.status, TraceStatus::kMiss);
  p.max_steps = 1;
  const TraceResult budget =
      sphere_trace(s, make_vec3(3.0f, 0.0f, 0.0f), make_vec3(-1, 0, 0), 0.0f, 10.0f, p);
  EXPECT_EQ(budget.status, TraceStatus::kMaxSteps);
  EXPECT_EQ(budget.samples, 1);
  EXPECT_LE(budget.t_m, 2.0f);  // never past the surface at t = 2
}

TEST(RenderTrace, RotationMatrixIsOrthonormalForUnnormalisedQuaternions) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), scale(0.999f, 1.001f);
  for (int i = 0; i < 2000; ++i) {
    Quat q{u(rng), u(rng), u(rng), u(rng)};
    const double n =
        std::sqrt(double(q.w) * q.w + double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z);
    if (n < 0.1) continue;
    const float s = scale(rng) / float(n);
    q = Quat{q.w * s, q.x * s, q.y * s, q.z * s};
    const Mat3 r = rotation_matrix(q);
    const Vec3 rows[3] = {r.row0, r.row1, r.row2};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        EXPECT_NEAR(dot(rows[a], rows[b]), a == b ? 1.0f : 0.0f, 2e-6f) << i;
    // against the double-precision rotation v' = q v q* / |q|^2 of a test vector
    const double w = q.w, x = q.x, y = q.y, z = q.z, n2 = w * w + x * x + y * y + z * z;
    const Vec3d v{0.3, -0.7, 0.2};
    // v' = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z), for unit q; scaled by 1/|q|^2
    const Vec3d uu{x, y, z};
    const auto cross = [](Vec3d a, Vec3d b) {
      return Vec3d{a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
    };
    const Vec3d uv = cross(uu, v), uuv = cross(uu, uv);
    const Vec3d want = v + (uv * (2.0 * w) + uuv * 2.0) * (1.0 / n2);
    const Vec3 got = mat_mul(r, make_vec3(0.3f, -0.7f, 0.2f));
    EXPECT_NEAR(got.x, want.x, 2e-6) << i;
    EXPECT_NEAR(got.y, want.y, 2e-6) << i;
    EXPECT_NEAR(got.z, want.z, 2e-6) << i;
  }
}

TEST(RenderTrace, ComposeAppliesInnerThenOuter) {
  RigidTransform T_a_b{make_vec3(1.0f, 2.0f, 3.0f), Quat{0.70710678f, 0.0f, 0.0f, 0.70710678f}};
  RigidTransform T_b_c{make_vec3(0.5f, 0.0f, 0.0f), Quat{0.70710678f, 0.70710678f, 0.0f, 0.0f}};
  const RigidTransform T_a_c = compose(T_a_b, T_b_c);
  // c's origin: b's (0.5, 0, 0), yawed 90 degrees into a: (0, 0.5, 0) + (1, 2, 3)
  EXPECT_NEAR(T_a_c.translation_m.x, 1.0f, 1e-6f);
  EXPECT_NEAR(T_a_c.translation_m.y, 2.5f, 1e-6f);
  EXPECT_NEAR(T_a_c.translation_m.z, 3.0f, 1e-6f);
  // c's y axis: rolled 90 degrees about x into b's z, which yaw leaves as a's z
  const Vec3 y_c = mat_mul(rotation_matrix(T_a_c.rotation), make_vec3(0.0f, 1.0f, 0.0f));
  EXPECT_NEAR(y_c.x, 0.0f, 1e-6f);
  EXPECT_NEAR(y_c.y, 0.0f, 1e-6f);
  EXPECT_NEAR(y_c.z, 1.0f, 1e-6f);
}

TEST(RenderTrace, PinholeDirectionsFollowTheConvention) {
  PinholeIntrinsics k{4, 2, 2.0f, 2.0f, 2.0f, 1.0f};
  // top-left pixel looks left (+y) and up (+z); bottom-right looks right and down
  const Vec3 tl = pixel_direction_camera(k, 0, 0), br = pixel_direction_camera(k, 3, 1);
  EXPECT_EQ(tl.x, 1.0f);
  EXPECT_FLOAT_EQ(tl.y, 0.75f);  // -(0.5 - 2) / 2
  EXPECT_FLOAT_EQ(tl.z, 0.25f);  // -(0.5 - 1) / 2
  EXPECT_FLOAT_EQ(br.y, -0.75f);
  EXPECT_FLOAT_EQ(br.z, -0.25f);
}

TEST(RenderTrace, PoseLookingAtPointsBodyXAtTheTargetWithoutRoll) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> u(-10.0f, 10.0f);
  for (int i = 0; i < 1000; ++i) {
    const Vec3 from = make_vec3(u(rng), u(rng), u(rng)), to = make_vec3(u(rng), u(rng), u(rng));
    const std::array<float, 7> p = pose_looking_at(from, to);
    EXPECT_EQ(p[0], from.x);
    const Quat q{p[3], p[4], p[5], p[6]};
    EXPECT_NEAR(double(q.w) * q.w + double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z, 1.0,
                1e-6);
    const Mat3 r = rotation_matrix(q);
    const Vec3 x_axis = make_vec3(r.row0.x, r.row1.x, r.row2.x);
    const Vec3 y_axis = make_vec3(r.row0.y, r.row1.y, r.row2.y);
    const Vec3 want = (to - from) * (1.0f / norm(to - from));
    EXPECT_NEAR(x_axis.x, want.x, 1e-5f);
    EXPECT_NEAR(x_axis.y, want.y, 1e-5f);
    EXPECT_NEAR(x_axis.z, want.z, 1e-5f);
    EXPECT_NEAR(y_axis.z, 0.0f, 1e-6f) << "no roll: body y stays horizontal";
  }
  const std::array<float, 7> same = pose_looking_at(make_vec3(1, 2, 3), make_vec3(1, 2, 3));
  EXPECT_EQ(same[3], 1.0f);
}

}  // namespace
}  // namespace aerobatch
