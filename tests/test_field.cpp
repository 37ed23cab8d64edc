// Properties of the signed distance field and of its trilinear samples (query_field), on generated
// worlds (forest, maze) and on random occupancy with an off-zero origin:
//  * the ESDF is 1-Lipschitz on the voxel lattice: 6-neighbours differ by at most one voxel;
//  * the trilinear gradient never exceeds sqrt(3) in norm, inside the grid or outside it;
//  * the analytic gradient is the derivative of the interpolant (central differences on the
//    library's own samples, and an independent double-precision interpolation of the corners);
//  * a sample at a voxel centre is that voxel's value, bit for bit;
//  * outside the grid a point samples as its clamp onto the box of centres, with a zero gradient
//    along every clamped axis;
//  * a grid with no obstacle reads +cap everywhere, one with no free voxel -cap (no NaN or inf).
// Every output buffer is poisoned with NaN before each run and every element is checked.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "envs/esdf.h"
#include "envs/field_query.h"
#include "envs/world_batch.h"
#include "host/buffer.h"
#include "tests/support/backends.h"

namespace aerobatch {
namespace {

constexpr double kEps = 1.0 / 16777216.0;  // 2^-24: float's unit roundoff

// One batch of fields on one backend, with its host copy.
struct Field {
  std::string name;
  Buffer<float> device;
  std::vector<float> host;
  EsdfBatchView view;

  float at(int64_t env, int i, int j, int k) const {
    return host[size_t(env * view.shape.voxels() + view.shape.index(i, j, k))];
  }
};

Field world_field(Backend b, Family family, int64_t count) {
  WorldSpec spec;
  spec.family = family;
  spec.seed = 7;
  WorldBatch batch = WorldBatch::generate(b, spec, 0, count);
  Field f;
  f.name = std::string(family_name(family)) + " on " + backend_name(b);
  f.device = Buffer<float>(b, batch.esdf().size());
  f.device.copy_from(batch.esdf());
  f.host = f.device.to_host();
  f.view = batch.view();
  f.view.distance_m = f.device.data();
  return f;
}

// Random occupancy on an odd grid. The origin and resolution are dyadic so that voxel centres,
// the box of centres and grid coordinates are exact in float (the bitwise checks rely on it).
Field random_field(Backend b, double density, uint32_t seed) {
  const GridShape s{37, 29, 17};
  const int64_t n_envs = 2;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<uint8_t> occ(size_t(n_envs * s.voxels()));
  for (auto& o : occ) o = u(rng) < density ? 1 : 0;
  Buffer<uint8_t> d_occ = buffer_from_host(b, occ);
  Field f;
  f.name = "random " + std::to_string(density) + " on " + backend_name(b);
  f.device = Buffer<float>(b, int64_t(occ.size()));
  f.device.fill_bytes(0xFF);
  signed_edt(b, d_occ.data(), f.device.data(), n_envs, s, 0.25f);
  f.host = f.device.to_host();
  f.view.distance_m = f.device.data();
  f.view.n_envs = n_envs;
  f.view.shape = s;
  f.view.resolution_m = 0.25f;
  f.view.origin_m = make_vec3(-3.5f, 1.25f, 0.75f);
  return f;
}

std::vector<Field> fields_under_test(Backend b) {
  std::vector<Field> out;
  out.push_back(world_field(b, Family::kForest, 2));
  out.push_back(world_field(b, Family::kMaze, 2));
  out.push_back(random_field(b, 0.02, 11));
  out.push_back(random_field(b, 0.3, 12));
  return out;
}

struct Samples {
  std::vector<float> distance, gradient;
};

// points: (n_envs, per_env, 3) on the host; runs query_field on the field's backend.
Samples query(const Field& f, const std::vector<float>& points) {
  const Backend b = f.device.backend();
  const int64_t per_env = int64_t(points.size()) / 3 / f.view.n_envs;
  Buffer<float> d_points = buffer_from_host(b, points);
  Buffer<float> d_dist(b, f.view.n_envs * per_env), d_grad(b, f.view.n_envs * per_env * 3);
  d_dist.fill_bytes(0xFF);
  d_grad.fill_bytes(0xFF);
  query_field(b, f.view, d_points.data(), per_env, d_dist.data(), d_grad.data());
  return {d_dist.to_host(), d_grad.to_host()};
}

Vec3 grid_low(const Field& f) { return f.view.origin_m; }
Vec3 grid_high(const Field& f) {
  const GridShape s = f.view.shape;
  return f.view.origin_m +
         make_vec3(float(s.nx - 1), float(s.ny - 1), float(s.nz - 1)) * f.view.resolution_m;
}

bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// ---- (a) 1-Lipschitz on the lattice -------------------------------------------------------------

TEST(Field, NeighboursDifferByAtMostOneVoxel) {
  for (Backend b : testing::backends_under_test()) {
    for (const Field& f : fields_under_test(b)) {
      const GridShape s = f.view.shape;
      const double limit = double(f.view.resolution_m) * (1.0 + 1e-6);
      int64_t pairs = 0;
      for (int64_t e = 0; e < f.view.n_envs; ++e)
        for (int k = 0; k < s.nz; ++k)
          for (int j = 0; j < s.ny; ++j)
            for (int i = 0; i < s.nx; ++i) {
              const float v = f.at(e, i, j, k);
              ASSERT_TRUE(std::isfinite(v)) << f.name << " env " << e;
              const int nb[3][3] = {{i + 1, j, k}, {i, j + 1, k}, {i, j, k + 1}};
              for (const auto& n : nb) {
                if (n[0] >= s.nx || n[1] >= s.ny || n[2] >= s.nz) continue;
                const float w = f.at(e, n[0], n[1], n[2]);
                ++pairs;
                ASSERT_LE(std::fabs(double(v) - double(w)), limit)
                    << f.name << " env " << e << " voxel (" << i << "," << j << "," << k << ") "
                    << v << " next to (" << n[0] << "," << n[1] << "," << n[2] << ") " << w;
              }
            }
      EXPECT_GT(pairs, 0) << f.name;
    }
  }
}

// ---- (b) gradient norm bound --------------------------------------------------------------------

TEST(Field, GradientNormAtMostSqrt3) {
  for (Backend b : testing::backends_under_test()) {
    for (const Field& f : fields_under_test(b)) {
      // 10^5 points per field: uniform over the box of centres grown by 3 voxels on every side
      const int64_t per_env = 100000 / f.view.n_envs;
      const Vec3 lo = grid_low(f), hi = grid_high(f);
      const double pad = 3.0 * f.view.resolution_m;
      std::mt19937 rng(5);
      std::uniform_real_distribution<double> ux(lo.x - pad, hi.x + pad), uy(lo.y - pad, hi.y + pad),
          uz(lo.z - pad, hi.z + pad);
      std::vector<float> pts;
      int64_t outside = 0;
      for (int64_t q = 0; q < f.view.n_envs * per_env; ++q) {
        const float x = float(ux(rng)), y = float(uy(rng)), z = float(uz(rng));
        outside += (x < lo.x || x > hi.x || y < lo.y || y > hi.y || z < lo.z || z > hi.z) ? 1 : 0;
        pts.insert(pts.end(), {x, y, z});
      }
      ASSERT_GT(outside, 1000) << f.name;
      const Samples out = query(f, pts);
      const double bound = std::sqrt(3.0) + 1e-5;
      double largest = 0.0;
      for (size_t q = 0; q < out.distance.size(); ++q) {
        ASSERT_TRUE(std::isfinite(out.distance[q])) << f.name << " point " << q;
        const double gx = out.gradient[3 * q], gy = out.gradient[3 * q + 1],
                     gz = out.gradient[3 * q + 2];
        ASSERT_TRUE(std::isfinite(gx) && std::isfinite(gy) && std::isfinite(gz))
            << f.name << " point " << q;
        const double norm = std::sqrt(gx * gx + gy * gy + gz * gz);
        largest = std::max(largest, norm);
        ASSERT_LE(norm, bound) << f.name << " point " << q << " at (" << pts[3 * q] << ", "
                               << pts[3 * q + 1] << ", " << pts[3 * q + 2] << ")";
      }
      EXPECT_GT(largest, 0.5) << f.name;  // the field is not flat: the check had something to see
    }
  }
}

// ---- (c) the analytic gradient is the interpolant's derivative ----------------------------------

// The trilinear interpolant of env e and its gradient in double, from the eight corners of the
// cell that holds grid coordinate g (each coordinate strictly inside a cell), by the product form
// f = sum over corners of c * prod(w or 1 - w).
struct Reference {
  double distance;
  double gradient[3];
  double max_corner;  // the largest |corner value|: the scale of float rounding
};
Reference reference_sample(const Field& f, int64_t e, const double g[3]) {
  int c0[3];
  double w[3];
  for (int a = 0; a < 3; ++a) {
    c0[a] = int(std::floor(g[a]));
    w[a] = g[a] - c0[a];
  }
  Reference r{0.0, {0.0, 0.0, 0.0}, 0.0};
  for (int corner = 0; corner < 8; ++corner) {
    const int o[3] = {corner & 1, (corner >> 1) & 1, (corner >> 2) & 1};
    const double c = f.at(e, c0[0] + o[0], c0[1] + o[1], c0[2] + o[2]);
    r.max_corner = std::max(r.max_corner, std::fabs(c));
    double weight[3], dweight[3];
    for (int a = 0; a < 3; ++a) {
      weight[a] = o[a] ? w[a] : 1.0 - w[a];
      dweight[a] = o[a] ? 1.0 : -1.0;
    }
    r.distance += c * weight[0] * weight[1] * weight[2];
    r.gradient[0] += c * dweight[0] * weight[1] * weight[2];
    r.gradient[1] += c * weight[0] * dweight[1] * weight[2];
    r.gradient[2] += c * weight[0] * weight[1] * dweight[2];
  }
  for (double& gr : r.gradient) gr /= double(f.view.resolution_m);
  return r;
}

TEST(Field, GradientMatchesFiniteDifferencesAndTheInterpolant) {
  for (Backend b : testing::backends_under_test()) {
    for (const Field& f : fields_under_test(b)) {
      const GridShape s = f.view.shape;
      const int n[3] = {s.nx, s.ny, s.nz};
      const float o[3] = {f.view.origin_m.x, f.view.origin_m.y, f.view.origin_m.z};
      const float res = f.view.resolution_m;
      const float h = 1e-3f * res;
      const int64_t samples_per_env = 2000;
      // per sample 7 points: p, then p - h e_a and p + h e_a for a = x, y, z
      std::mt19937 rng(17);
      std::uniform_real_distribution<double> frac(0.01, 0.99);
      std::vector<float> pts;
      for (int64_t q = 0; q < f.view.n_envs * samples_per_env; ++q) {
        float p[3];
        for (int a = 0; a < 3; ++a) {
          std::uniform_int_distribution<int> cell(0, n[a] - 2);
          p[a] = o[a] + float((cell(rng) + frac(rng)) * double(res));
        }
        pts.insert(pts.end(), {p[0], p[1], p[2]});
        for (int a = 0; a < 3; ++a)
          for (float sign : {-1.0f, 1.0f}) {
            float pa[3] = {p[0], p[1], p[2]};
            pa[a] = p[a] + sign * h;
            pts.insert(pts.end(), {pa[0], pa[1], pa[2]});
          }
      }
      const Samples out = query(f, pts);
      const double omax = std::max({std::fabs(o[0]), std::fabs(o[1]), std::fabs(o[2])}) / res;
      const double gmax = double(std::max({n[0], n[1], n[2]}));
      for (int64_t q = 0; q < f.view.n_envs * samples_per_env; ++q) {
        const int64_t e = q / samples_per_env;
        const size_t base = size_t(q) * 7;
        double g[3];
        for (int a = 0; a < 3; ++a) {
          g[a] = (double(pts[3 * base + a]) - o[a]) / res;
          ASSERT_GT(g[a] - std::floor(g[a]), 0.005) << f.name;
          ASSERT_LT(g[a] - std::floor(g[a]), 0.995) << f.name;
        }
        const Reference ref = reference_sample(f, e, g);
        // float rounding scales (derived in the comments of this file's header): the lerps
        // round at most ~32 eps M (M the largest corner), and the grid coordinate the library
        // computes from p is off by up to ~4 eps (|g| + |origin| / res + 1), which moves a
        // sample by at most sqrt(3) res times that and the gradient by at most 2 / res times it.
        const double coord_err = 4.0 * kEps * (gmax + omax + 1.0);
        const double dist_err = 32.0 * kEps * ref.max_corner + std::sqrt(3.0) * res * coord_err;
        const double grad_err = 16.0 * kEps * ref.max_corner / res + 2.0 * coord_err + 1e-6;
        ASSERT_TRUE(std::isfinite(out.distance[base])) << f.name << " sample " << q;
        ASSERT_NEAR(out.distance[base], ref.distance, dist_err) << f.name << " sample " << q;
        for (int a = 0; a < 3; ++a) {
          const double analytic = out.gradient[3 * base + a];
          ASSERT_TRUE(std::isfinite(analytic)) << f.name << " sample " << q;
          ASSERT_NEAR(analytic, ref.gradient[a], grad_err)
              << f.name << " sample " << q << " axis " << a;
          // central difference over the points actually queried; the interpolant is linear
          // along each axis inside a cell, so the difference has no truncation error
          const size_t minus = base + 1 + 2 * size_t(a), plus = minus + 1;
          const double step = double(pts[3 * plus + a]) - double(pts[3 * minus + a]);
          ASSERT_GT(step, 0.0);
          const double fd = (double(out.distance[plus]) - double(out.distance[minus])) / step;
          ASSERT_NEAR(analytic, fd, 2.0 * dist_err / step + grad_err)
              << f.name << " sample " << q << " axis " << a;
        }
      }
    }
  }
}

// ---- (d) exact at voxel centres -----------------------------------------------------------------

TEST(Field, SampleAtAVoxelCentreIsTheVoxelValue) {
  for (Backend b : testing::backends_under_test()) {
    for (const Field& f : fields_under_test(b)) {
      const GridShape s = f.view.shape;
      const float res = f.view.resolution_m;
      const Vec3 o = f.view.origin_m;
      std::vector<float> pts;
      pts.reserve(size_t(f.view.n_envs * s.voxels() * 3));
      for (int64_t e = 0; e < f.view.n_envs; ++e)
        for (int k = 0; k < s.nz; ++k)
          for (int j = 0; j < s.ny; ++j)
            for (int i = 0; i < s.nx; ++i)
              pts.insert(pts.end(),
                         {o.x + float(i) * res, o.y + float(j) * res, o.z + float(k) * res});
      const Samples out = query(f, pts);
      for (size_t v = 0; v < out.distance.size(); ++v) {
        ASSERT_TRUE(same_bits(out.distance[v], f.host[v]))
            << f.name << " voxel " << v << " sampled " << out.distance[v] << " stored " << f.host[v]
            << " at (" << pts[3 * v] << ", " << pts[3 * v + 1] << ", " << pts[3 * v + 2] << ")";
        for (int a = 0; a < 3; ++a)
          ASSERT_TRUE(std::isfinite(out.gradient[3 * v + a])) << f.name << " voxel " << v;
      }
    }
  }
}

// ---- (e) outside the grid -----------------------------------------------------------------------

TEST(Field, OutsideSamplesAsTheClampedPoint) {
  for (Backend b : testing::backends_under_test()) {
    for (const Field& f : fields_under_test(b)) {
      const Vec3 lo = grid_low(f), hi = grid_high(f);
      const float l[3] = {lo.x, lo.y, lo.z}, u[3] = {hi.x, hi.y, hi.z};
      const float res = f.view.resolution_m;
      const int64_t per_env = 4000;
      std::mt19937 rng(23);
      std::uniform_real_distribution<double> unit(0.0, 1.0);
      std::uniform_int_distribution<int> side(0, 2);  // 0: below, 1: inside, 2: above
      // pairs: the outside point, then its clamp onto the box of centres
      std::vector<float> pts;
      std::vector<int> clamped_axes;  // bit a set: axis a was clamped
      for (int64_t q = 0; q < f.view.n_envs * per_env; ++q) {
        float p[3], c[3];
        int mask = 0;
        while (mask == 0) {
          for (int a = 0; a < 3; ++a) {
            const int where = side(rng);
            const double beyond = (0.001 + 5.0 * unit(rng)) * res;
            if (where == 0)
              p[a] = float(l[a] - beyond);
            else if (where == 2)
              p[a] = float(u[a] + beyond);
            else
              p[a] = float(l[a] + unit(rng) * (u[a] - l[a]));
            c[a] = std::min(std::max(p[a], l[a]), u[a]);
            if (c[a] != p[a]) mask |= 1 << a;
          }
        }
        clamped_axes.push_back(mask);
        pts.insert(pts.end(), {p[0], p[1], p[2], c[0], c[1], c[2]});
      }
      // per_env pairs per env, env-major: a pair never straddles two envs
      const Samples out = query(f, pts);
      for (size_t q = 0; q < clamped_axes.size(); ++q) {
        const size_t po = 2 * q, pc = 2 * q + 1;
        ASSERT_TRUE(std::isfinite(out.distance[po])) << f.name << " pair " << q;
        ASSERT_TRUE(same_bits(out.distance[po], out.distance[pc]))
            << f.name << " pair " << q << ": " << out.distance[po] << " vs clamped "
            << out.distance[pc];
        for (int a = 0; a < 3; ++a) {
          const float go = out.gradient[3 * po + a], gc = out.gradient[3 * pc + a];
          if (clamped_axes[q] & (1 << a)) {
            ASSERT_EQ(go, 0.0f) << f.name << " pair " << q << " axis " << a;
            ASSERT_EQ(gc, 0.0f) << f.name << " pair " << q << " axis " << a << " (on the face)";
          } else {
            ASSERT_TRUE(std::isfinite(go)) << f.name << " pair " << q;
            ASSERT_TRUE(same_bits(go, gc)) << f.name << " pair " << q << " axis " << a;
          }
        }
      }
    }
  }
}

// ---- (f) empty and full grids -------------------------------------------------------------------

TEST(Field, EmptyAndFullGridsReadTheCap) {
  const GridShape s{23, 9, 14};
  const float res = 0.3f;
  const float cap = esdf_cap_m(s, res);
  ASSERT_TRUE(std::isfinite(cap));
  ASSERT_NEAR(cap, std::sqrt(23.0 * 23 + 9 * 9 + 14 * 14) * res, 1e-5);
  for (Backend b : testing::backends_under_test()) {
    for (uint8_t fill : {uint8_t(0), uint8_t(1)}) {
      const float expect = fill ? -cap : cap;
      const std::vector<uint8_t> occ(size_t(3 * s.voxels()), fill);
      Buffer<uint8_t> d_occ = buffer_from_host(b, occ);
      Field f;
      f.name = std::string(fill ? "full" : "empty") + " on " + backend_name(b);
      f.device = Buffer<float>(b, int64_t(occ.size()));
      f.device.fill_bytes(0xFF);
      signed_edt(b, d_occ.data(), f.device.data(), 3, s, res);
      f.host = f.device.to_host();
      for (size_t v = 0; v < f.host.size(); ++v)
        ASSERT_TRUE(same_bits(f.host[v], expect)) << f.name << " voxel " << v << " " << f.host[v];
      f.view = {f.device.data(), 3, s, res, make_vec3(1.0f, -2.0f, 0.5f)};
      std::mt19937 rng(3);
      std::uniform_real_distribution<double> u(-20.0, 20.0);
      std::vector<float> pts(size_t(3 * 3000 * 3));
      for (float& p : pts) p = float(u(rng));
      const Samples out = query(f, pts);
      for (size_t q = 0; q < out.distance.size(); ++q) {
        ASSERT_TRUE(same_bits(out.distance[q], expect)) << f.name << " point " << q;
        for (int a = 0; a < 3; ++a) ASSERT_EQ(out.gradient[3 * q + a], 0.0f) << f.name;
      }
    }
    // the empty family's worlds are the same: no obstacle anywhere
    const Field empty = world_field(b, Family::kEmpty, 2);
    const float world_cap = esdf_cap_m(empty.view.shape, empty.view.resolution_m);
    for (size_t v = 0; v < empty.host.size(); ++v)
      ASSERT_TRUE(same_bits(empty.host[v], world_cap)) << empty.name << " voxel " << v;
  }
}

}  // namespace
}  // namespace aerobatch
