// The signed EDT of voxelised analytic shapes against the closed-form signed distance to the true
// surface: an axis-aligned half space, tilted half spaces and a sphere. A voxel is occupied iff
// its centre is strictly inside the shape.
//
// Units below: r = res / 2. E(p) is the library's value at centre p, D(p) the exact signed
// distance from p to the true surface (positive outside the shape, negative inside). The library
// defines E(p) = +-(|p - q| - r), q the nearest centre of the other class.
//
// Discretisation bounds (all derived here, none measured):
//  * Lower: every centre of the other class lies on the other side of the true surface, so
//    |p - q| >= |D| and E - D >= -r on free voxels (E - D <= r on occupied ones, by symmetry):
//    |E| >= |D| - r everywhere.
//  * Upper: let s be the surface point nearest p, n the normal there pointing to p's side, and
//    y = s - n t, t = sqrt(3) r + eps, a point on the other side. When the shape (and, for
//    occupied p, its complement) contains the ball of radius sqrt(3) r about y (true for a half
//    space, and for a sphere of radius > sqrt(3) r), the centre q nearest y (|q - y| <= sqrt(3) r,
//    half a voxel diagonal) is of the other class, so |p - q| <= |D| + 2 sqrt(3) r, and
//    |E| <= |D| + (2 sqrt(3) - 1) r = |D| + (sqrt(3) - 1/2) res. This needs q inside the grid
//    (nothing outside it counts), which the tests check per voxel or arrange by the geometry.
//  So -res/2 <= |E| - |D| <= (sqrt(3) - 1/2) res, plus float rounding (1e-5 res here). The lower
//  bound is tight; the upper one is not (errors seen on these shapes stay within +-res/2), but it
//  is the one proven here, so it is the one asserted.
//  * Axis-aligned half space z < h: on a grid column the nearest other-class centre is straight
//    up or down, so E = z - z_face on every voxel, z_face = the voxel face between the last
//    occupied and first free centre: E - D = h - z_face, one constant in (-r, r], and exactly 0
//    (E equals the correctly rounded closed form bit for bit) when h lies on a voxel face.
// The tests also assert that the largest error seen exceeds 0.1 res, so a bound check that
// cannot fail (say, an E that tracks D exactly by construction) would be noticed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "envs/esdf.h"
#include "host/buffer.h"
#include "tests/support/backends.h"

namespace aerobatch {
namespace {

constexpr double kRoundingSlack = 1e-5;  // in units of res: float sqrt, subtraction, product

std::vector<float> run_edt(Backend b, const std::vector<uint8_t>& occ, GridShape s, float res) {
  Buffer<uint8_t> d_occ = buffer_from_host(b, occ);
  Buffer<float> d_out(b, int64_t(occ.size()));
  d_out.fill_bytes(0xFF);  // NaN: an unwritten voxel fails every comparison below
  signed_edt(b, d_occ.data(), d_out.data(), 1, s, res, EdtMethod::kAuto);
  return d_out.to_host();
}

struct Voxel {
  int i, j, k;
};
Voxel voxel_of(GridShape s, size_t v) {
  return {int(v % size_t(s.nx)), int((v / size_t(s.nx)) % size_t(s.ny)),
          int(v / (size_t(s.nx) * size_t(s.ny)))};
}

// ---- axis-aligned half space --------------------------------------------------------------------

struct AxisCase {
  float res;
  double h_voxels;  // the plane z = h, in voxels from the centre of layer 0
};

class EdtAxisHalfSpace : public ::testing::TestWithParam<AxisCase> {};

TEST_P(EdtAxisHalfSpace, ConstantOffsetFromTheVoxelFace) {
  const AxisCase c = GetParam();
  const GridShape s{7, 5, 23};
  const double res = double(c.res);
  const double h = c.h_voxels * res;
  std::vector<uint8_t> occ(size_t(s.voxels()));
  int first_free = s.nz;
  for (size_t v = 0; v < occ.size(); ++v) {
    const Voxel p = voxel_of(s, v);
    occ[v] = double(p.k) * res < h ? 1 : 0;
    if (!occ[v]) first_free = std::min(first_free, p.k);
  }
  ASSERT_GT(first_free, 0);
  ASSERT_LT(first_free, s.nz);
  const double z_face = (double(first_free) - 0.5) * res;
  const double offset = h - z_face;  // the derived constant E - D
  ASSERT_GT(offset, -0.5 * res);
  ASSERT_LE(offset, 0.5 * res);
  const bool on_face = offset == 0.0;
  for (Backend b : testing::backends_under_test()) {
    const std::vector<float> got = run_edt(b, occ, s, c.res);
    for (size_t v = 0; v < got.size(); ++v) {
      const Voxel p = voxel_of(s, v);
      const double exact = double(p.k) * res - h;  // signed distance to the true plane
      ASSERT_TRUE(std::isfinite(got[v])) << backend_name(b) << " voxel " << v;
      if (on_face) {
        // E = (m - 1/2) res_f for an integer m, and so is the closed form: one rounding each
        ASSERT_EQ(got[v], float(exact)) << backend_name(b) << " voxel " << v << " k " << p.k;
      } else {
        ASSERT_NEAR(double(got[v]) - exact, offset, kRoundingSlack * res)
            << backend_name(b) << " voxel " << v << " k " << p.k;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Planes, EdtAxisHalfSpace,
                         ::testing::Values(AxisCase{0.25f, 10.5}, AxisCase{0.3f, 7.5},
                                           AxisCase{0.3f, 7.1}, AxisCase{0.3f, 7.9},
                                           AxisCase{0.5f, 3.0}, AxisCase{0.5f, 3.999},
                                           AxisCase{0.1f, 15.5}),
                         [](const ::testing::TestParamInfo<AxisCase>& param_info) {
                           return "case" + std::to_string(param_info.index);
                         });

// ---- shapes with the general bound --------------------------------------------------------------

struct ErrorStats {
  double min_err = 1e30, max_err = -1e30;  // of |E| - |D| in units of res, where both bounds hold
  int64_t upper_checked = 0;               // voxels where both bounds were checked
};

// Checks the derived bounds on every voxel. `upper_ok(v)` says whether the upper bound's
// construction stays inside the grid for voxel v.
template <class Exact, class UpperOk>
ErrorStats check_bounds(Backend b, const std::vector<float>& got, GridShape s, double res,
                        const std::vector<uint8_t>& occ, const Exact& exact,
                        const UpperOk& upper_ok) {
  ErrorStats st;
  const double upper = std::sqrt(3.0) - 0.5 + kRoundingSlack;
  const double lower = -0.5 - kRoundingSlack;
  for (size_t v = 0; v < got.size(); ++v) {
    const Voxel p = voxel_of(s, v);
    const double d = exact(p);  // signed, metres
    EXPECT_TRUE(std::isfinite(got[v])) << backend_name(b) << " voxel " << v;
    // the sign follows the class: occupied iff the centre is inside (d < 0)
    EXPECT_EQ(got[v] < 0.0f, occ[v] != 0) << backend_name(b) << " voxel " << v;
    const double err = (std::fabs(double(got[v])) - std::fabs(d)) / res;
    EXPECT_GE(err, lower) << backend_name(b) << " voxel " << v << " exact " << d << " got "
                          << got[v];
    if (upper_ok(p, d)) {
      ++st.upper_checked;
      EXPECT_LE(err, upper) << backend_name(b) << " voxel " << v << " exact " << d << " got "
                            << got[v];
      st.min_err = std::min(st.min_err, err);
      st.max_err = std::max(st.max_err, err);
    }
    if (::testing::Test::HasFailure()) break;
  }
  return st;
}

struct TiltCase {
  double nx, ny, nz;  // not normalised
  double c_voxels;    // the plane n . x = c, x in voxels from voxel (0, 0, 0)
};

class EdtTiltedHalfSpace : public ::testing::TestWithParam<TiltCase> {};

TEST_P(EdtTiltedHalfSpace, WithinTheDerivedBound) {
  const TiltCase t = GetParam();
  const GridShape s{31, 27, 25};
  const float res_f = 0.2f;
  const double res = double(res_f);
  const double len = std::sqrt(t.nx * t.nx + t.ny * t.ny + t.nz * t.nz);
  const double n[3] = {t.nx / len, t.ny / len, t.nz / len};
  // signed distance in voxels: n . x - c, positive on the free side
  const auto dist_vox = [&](double x, double y, double z) {
    return n[0] * x + n[1] * y + n[2] * z - t.c_voxels;
  };
  std::vector<uint8_t> occ(size_t(s.voxels()));
  for (size_t v = 0; v < occ.size(); ++v) {
    const Voxel p = voxel_of(s, v);
    occ[v] = dist_vox(p.i, p.j, p.k) < 0.0 ? 1 : 0;
  }
  const auto exact = [&](Voxel p) { return dist_vox(p.i, p.j, p.k) * res; };
  // the upper bound's centre: round(p -+ (|D| + sqrt(3)/2) n), in voxels; it must be in the grid
  const auto upper_ok = [&](Voxel p, double d_m) {
    const double dv = d_m / res;
    const double step = (std::fabs(dv) + std::sqrt(3.0) / 2.0 + 1e-6) * (dv >= 0 ? -1.0 : 1.0);
    const double q[3] = {std::round(p.i + step * n[0]), std::round(p.j + step * n[1]),
                         std::round(p.k + step * n[2])};
    return q[0] >= 0 && q[0] <= s.nx - 1 && q[1] >= 0 && q[1] <= s.ny - 1 && q[2] >= 0 &&
           q[2] <= s.nz - 1;
  };
  for (Backend b : testing::backends_under_test()) {
    const std::vector<float> got = run_edt(b, occ, s, res_f);
    const ErrorStats st = check_bounds(b, got, s, res, occ, exact, upper_ok);
    EXPECT_GT(st.upper_checked, s.voxels() / 2) << backend_name(b);
    EXPECT_GT(st.max_err, 0.1) << backend_name(b) << " min " << st.min_err;
    EXPECT_LT(st.min_err, -0.1) << backend_name(b) << " max " << st.max_err;
  }
}

INSTANTIATE_TEST_SUITE_P(Planes, EdtTiltedHalfSpace,
                         ::testing::Values(TiltCase{0.3, -0.2, 1.0, 11.37},
                                           TiltCase{1.0, 1.0, 1.0, 24.61},
                                           TiltCase{-0.45, 0.9, 0.2, 6.02},
                                           TiltCase{0.05, 0.03, 1.0, 12.5}),
                         [](const ::testing::TestParamInfo<TiltCase>& param_info) {
                           return "case" + std::to_string(param_info.index);
                         });

TEST(EdtSphere, WithinTheDerivedBound) {
  // R = 6 voxels about an off-grid centre; the grid keeps R + sqrt(3) voxels (the farthest
  // centre the upper bound uses) inside it on every side, so the bound holds on every voxel.
  const GridShape s{24, 22, 20};
  const float res_f = 0.25f;
  const double res = double(res_f);
  const double centre[3] = {11.37, 10.61, 9.83};  // voxels
  const double radius = 6.0;
  for (int a = 0; a < 3; ++a) {
    const int n = a == 0 ? s.nx : a == 1 ? s.ny : s.nz;
    ASSERT_GE(centre[a] - radius - std::sqrt(3.0), 0.0);
    ASSERT_LE(centre[a] + radius + std::sqrt(3.0), double(n - 1));
  }
  const auto dist_vox = [&](Voxel p) {
    const double dx = p.i - centre[0], dy = p.j - centre[1], dz = p.k - centre[2];
    return std::sqrt(dx * dx + dy * dy + dz * dz) - radius;
  };
  std::vector<uint8_t> occ(size_t(s.voxels()));
  for (size_t v = 0; v < occ.size(); ++v) occ[v] = dist_vox(voxel_of(s, v)) < 0.0 ? 1 : 0;
  const auto exact = [&](Voxel p) { return dist_vox(p) * res; };
  for (Backend b : testing::backends_under_test()) {
    const std::vector<float> got = run_edt(b, occ, s, res_f);
    const ErrorStats st =
        check_bounds(b, got, s, res, occ, exact, [](Voxel, double) { return true; });
    EXPECT_EQ(st.upper_checked, s.voxels());
    EXPECT_GT(st.max_err, 0.1) << backend_name(b) << " min " << st.min_err;
    EXPECT_LT(st.min_err, -0.1) << backend_name(b) << " max " << st.max_err;
  }
}

}  // namespace
}  // namespace aerobatch
