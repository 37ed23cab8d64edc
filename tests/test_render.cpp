// The batched depth renderer on every backend this build has.
//
// Analytic scenes. Each env's ESDF is the closed-form signed distance of a sphere, a box or a
// tilted half space sampled at the voxel centres (tests/support/analytic_scenes.h), res h = 0.1 m.
// Every pixel's ray is rebuilt here in double from the documented camera model and compared with
//  (1) a dense double-precision march (step h / 8, bisected) of an independent trilinear
//      interpolant of the same grid: on every ray the trace stops before the first point where the
//      interpolant reads below -1e-5 m (float evaluation), plus the refinement's last bracket; a
//      ray with no return has no such point before it leaves the grid; at least 99% of the hits
//      land on the interpolant's first zero crossing within that tolerance, and the others are
//      threshold hits where the interpolant reads within the hit threshold;
//  (2) the closed-form ray-surface distance, within the discretisation bound derived here:
//   * half space: f is affine and trilinear interpolation reproduces affine functions exactly, so
//     the interpolant is f itself up to float rounding: |t - t_true| <= 2e-5 m / cos(incidence)
//     (field values of a few metres carry about 1e-6 m of float error; a fifth of a slope of
//     one leaves 2e-5 m);
//   * sphere of radius R: f = |p - c| - R is convex, and trilinear weights are a convex
//     combination of the corners whose barycentre is p, so by Jensen I f >= f: the interpolant's
//     surface lies inside the sphere and t >= t_R. The tensor-product interpolation error is at
//     most (h^2 / 8) * sum_i max |d2f/dxi2| over the cell, with d2f/dxi2 = (1 - n_i^2) / r <= 1 / r
//     and r >= R - sqrt(3) h in a cell touching the surface: I f - f <= delta = 3 h^2 / (8 (R -
//     sqrt(3) h)) (2.8 mm here). Where I f = 0, f >= -delta: the surface lies outside the sphere
//     of radius R - delta, so t <= t_{R - delta}. Asserted: t_R - tau <= t <= t_{R-delta} + tau;
//   * box: its signed distance is convex too, so t >= t_true - tau everywhere; and at a hit on a
//     face at least 4 h from the face's edges, the 8 corners of every cell near the hit lie where
//     f is the face's plane distance (corners are within sqrt(3) h of the hit, and inside points
//     stay nearer that face than any other for 2 sqrt(3) h < 4 h), so interpolation is exact there
//     and before it I f >= f > 0: |t - t_true| <= 2e-5 m / cos(incidence), as for the half space.
//  tau = 1e-4 m covers float rounding of values, positions and the rotated ray. The t bounds are
//  asserted on hits on the crossing at incidence cos >= 0.2. By the same convexity every hit lies
//  within the hit threshold of the true surface (or inside it, for the sphere by at most delta),
//  and no ray at cos > 0.2 that meets the sphere of radius R - delta, a box face away from its
//  edges or the half space inside the grid reads no return.
// Batching: an env's image (noise included) is the same rendered in a batch of 8 or alone, and
// run to run. Edge cases: a camera inside an obstacle, on the grid's boundary, outside it looking
// in or out, below min range, beyond max range, out of steps, a NaN pose. GPU == CPU bit for bit
// (portable and tiled kernels) where CUDA is present. The accuracy, crossing, edge-case and
// GPU == CPU checks run for both marches: exact, and on the 8-bit cell bounds far from surfaces.
// Every output is poisoned before each run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "envs/cell_bound.h"
#include "envs/corner_quads.h"
#include "envs/families/params.h"
#include "envs/sensors/camera_pose.h"
#include "envs/sensors/depth_camera.h"
#include "envs/world_batch.h"
#include "host/buffer.h"
#include "host/error.h"
#include "tests/support/analytic_scenes.h"
#include "tests/support/backends.h"

namespace aerobatch {
namespace {

using testing::AnalyticShape;
using testing::Vec3d;

constexpr double kPi = 3.14159265358979323846;

Vec3d to_d(Vec3 v) { return {v.x, v.y, v.z}; }

// ---- the analytic batch ------------------------------------------------------------------------

struct Scene {
  AnalyticShape shape;
  Vec3 eye_m, look_at_m;
};

struct AnalyticBatch {
  testing::GridFrame grid;
  std::vector<AnalyticShape> shapes;
  std::vector<float> field;  // (n_envs, nz, ny, nx)
  std::vector<float> poses;  // (n_envs, 7)

  int64_t n_envs() const { return int64_t(shapes.size()); }
  const float* env_field(int64_t e) const { return field.data() + e * grid.voxels(); }
};

testing::GridFrame analytic_grid() {
  testing::GridFrame g;
  g.nx = 64;
  g.ny = 60;
  g.nz = 56;
  g.resolution_m = 0.1;
  g.origin_m = {-3.125, -2.875, -2.75};  // dyadic: centres are exact in float
  return g;
}

AnalyticBatch analytic_batch(const std::vector<Scene>& scenes) {
  AnalyticBatch b;
  b.grid = analytic_grid();
  for (const Scene& s : scenes) {
    b.shapes.push_back(s.shape);
    const std::vector<float> f = testing::sample_at_centres(s.shape, b.grid);
    b.field.insert(b.field.end(), f.begin(), f.end());
    const std::array<float, 7> p = pose_looking_at(s.eye_m, s.look_at_m);
    b.poses.insert(b.poses.end(), p.begin(), p.end());
  }
  return b;
}

std::vector<Scene> analytic_scenes() {
  const AnalyticShape sphere = AnalyticShape::sphere({0.05, -0.1, 0.15}, 1.5);
  const AnalyticShape box = AnalyticShape::box({0.2, -0.1, 0.1}, {1.4, 1.2, 1.0});
  const AnalyticShape plane = AnalyticShape::half_space({0.2, 0.1, 1.0}, -0.8);
  return {
      {sphere, make_vec3(-2.9f, 0.3f, 0.2f), make_vec3(0.05f, -0.1f, 0.15f)},
      {sphere, make_vec3(0.7f, 2.6f, -1.3f), make_vec3(0.0f, 0.0f, 0.4f)},
      {box, make_vec3(-2.8f, -2.2f, 1.9f), make_vec3(0.2f, -0.1f, 0.1f)},
      {box, make_vec3(2.6f, 1.9f, -1.6f), make_vec3(0.0f, 0.0f, 0.3f)},
      {plane, make_vec3(-2.0f, -1.8f, 1.5f), make_vec3(1.0f, 1.0f, -1.5f)},
      {plane, make_vec3(2.2f, 0.5f, 2.0f), make_vec3(-0.5f, -0.3f, -1.2f)},
  };
}

// One render on one backend, every output poisoned first (NaN / 0xFF) and read back.
struct Rendered {
  std::vector<float> depth;
  std::vector<uint8_t> status;
  std::vector<uint16_t> samples, bound_samples;
};

// The two marches every guarantee is checked for: on the exact field all the way, and on the 8-bit
// cell bounds far from surfaces (envs/cell_bound.h).
// kBoundedSolve: the bounded march solving for the crossing in the cells that touch an obstacle.
// kExactQuads: the exact march reading its corners from CornerQuads (the same images, bit for bit)
// kExactSlope: the exact march with the cell-slope stride (DepthRenderConfig::cell_slope)
enum class March { kExact, kBounded, kBoundedSolve, kExactQuads, kExactSlope };
constexpr March kMarches[] = {March::kExact, March::kBounded, March::kBoundedSolve,
                              March::kExactQuads, March::kExactSlope};
const char* march_name(March m) {
  switch (m) {
    case March::kExact: return "exact march";
    case March::kBounded: return "bounded march";
    case March::kBoundedSolve: return "bounded march, solved";
    case March::kExactSlope: return "exact march, cell slope";
    case March::kExactQuads: break;
  }
  return "exact march, corner quads";
}

Rendered render_on(Backend b, const std::vector<float>& field, int64_t n_envs, GridShape shape,
                   float res, Vec3 origin, const std::vector<float>& poses,
                   const DepthRenderConfig& config, uint64_t first_env = 0, uint32_t frame = 0,
                   DepthKernel kernel = DepthKernel::kAuto, March march = March::kExact) {
  const Buffer<float> d_field = buffer_from_host(b, field);
  const Buffer<float> d_poses = buffer_from_host(b, poses);
  const int64_t n = n_envs * int64_t(config.cameras.size()) * config.cameras[0].intrinsics.width *
                    config.cameras[0].intrinsics.height;
  Buffer<float> depth(b, n);
  Buffer<uint8_t> status(b, n);
  Buffer<uint16_t> samples(b, n), bound_samples(b, n);
  depth.fill_bytes(0xFF);
  status.fill_bytes(0xFF);
  samples.fill_bytes(0xFF);
  bound_samples.fill_bytes(0xFF);
  EsdfBatchView v;
  v.distance_m = d_field.data();
  v.n_envs = n_envs;
  v.shape = shape;
  v.resolution_m = res;
  v.origin_m = origin;
  std::unique_ptr<CellBounds> bounds;
  std::unique_ptr<CornerQuads> quads;
  if (march == March::kBounded || march == March::kBoundedSolve)
    bounds = std::make_unique<CellBounds>(b, v, 1.0f / 16.0f);
  if (march == March::kExactQuads) quads = std::make_unique<CornerQuads>(b, v);
  DepthRenderConfig c = config;
  c.solve_surface_cells = march == March::kBoundedSolve;
  c.cell_slope = march == March::kExactSlope;
  render_depth(b, v, d_poses.data(), c, first_env, frame,
               DepthOutputs{depth.data(), status.data(), samples.data(), bound_samples.data()},
               kernel, bounds ? bounds->view() : CellBoundBatchView{},
               quads ? quads->view() : CornerQuadBatchView{});
  return {depth.to_host(), status.to_host(), samples.to_host(), bound_samples.to_host()};
}

Rendered render_analytic(Backend b, const AnalyticBatch& a, const DepthRenderConfig& config,
                         March march = March::kExact) {
  const testing::GridFrame& g = a.grid;
  return render_on(b, a.field, a.n_envs(), GridShape{g.nx, g.ny, g.nz}, float(g.resolution_m),
                   make_vec3(float(g.origin_m.x), float(g.origin_m.y), float(g.origin_m.z)),
                   a.poses, config, 0, 0, DepthKernel::kAuto, march);
}

// Every pixel written, finite, and nonzero exactly when valid.
void expect_well_formed(const Rendered& r, const std::string& what) {
  for (size_t i = 0; i < r.depth.size(); ++i) {
    ASSERT_TRUE(std::isfinite(r.depth[i])) << what << " pixel " << i;
    ASSERT_LE(r.status[i], kDepthBadPose) << what << " pixel " << i << " unwritten";
    ASSERT_EQ(r.depth[i] != kDepthNoReturn, r.status[i] == kDepthValid) << what << " pixel " << i;
  }
}

// ---- the independent ray, in double -------------------------------------------------------------

Vec3d rotate_d(double w, double x, double y, double z, Vec3d v) {
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  w /= n, x /= n, y /= n, z /= n;
  // v' = q v q*, expanded
  const Vec3d u{x, y, z};
  const auto cross = [](Vec3d a, Vec3d b) {
    return Vec3d{a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
  };
  const Vec3d t = cross(u, v) * 2.0;
  return v + t * w + cross(u, t);
}

struct RayD {
  Vec3d origin, dir;
  double axis_cos;  // optical-axis component of the unit direction
};

// Pixel (u, v): direction (1, -(u + 0.5 - cx) / fx, -(v + 0.5 - cy) / fy) in the camera frame
// (x forward, y left, z up), the camera at the body pose (identity mount).
RayD pixel_ray(const float* pose, const PinholeIntrinsics& k, int u, int v) {
  const Vec3d c{1.0, -((u + 0.5) - k.cx_px) / double(k.fx_px),
                -((v + 0.5) - k.cy_px) / double(k.fy_px)};
  const double n = testing::norm(c);
  RayD r;
  r.origin = {pose[0], pose[1], pose[2]};
  r.dir = rotate_d(pose[3], pose[4], pose[5], pose[6], c * (1.0 / n));
  r.axis_cos = 1.0 / n;
  return r;
}

// ---- analytic accuracy --------------------------------------------------------------------------

struct PixelRef {
  double t_zero = -1, t_deep = -1;  // dense march
  double t_true = -1;               // closed form (-1: no hit inside the grid)
  double cos_incidence = 0;
  double t_inner = -1;         // sphere: the closed form for radius R - delta
  bool face_interior = false;  // box: hit at least 4 h from the face's edges
  double t_end = 0;            // where the ray leaves the grid or the range
};

TEST(Render, AnalyticScenesMatchClosedFormAndDenseMarch) {
  const AnalyticBatch a = analytic_batch(analytic_scenes());
  const testing::GridFrame& g = a.grid;
  const PinholeIntrinsics k = pinhole_from_hfov(200, 150, 90.0);
  DepthRenderConfig config = single_camera_config(k, 0.0f, 20.0f);
  config.measure = DepthMeasure::kAlongRay;
  const double h = g.resolution_m;
  const double probe_m = config.probe_voxels * h, hit_m = config.hit_threshold_voxels * h;
  const double tol_march = probe_m / 64.0 + 5e-5;  // the last bracket, float evaluation
  const double tau = 1e-4;
  const double kDeep = 1e-5;
  const int64_t per_env = int64_t(k.width) * k.height;
  const int64_t n_rays = a.n_envs() * per_env;
  ASSERT_GE(n_rays, 100000);

  // the references, once for all backends
  std::vector<PixelRef> ref(static_cast<size_t>(n_rays));
#pragma omp parallel for schedule(dynamic, 64)
  for (int64_t i = 0; i < n_rays; ++i) {
    const int64_t e = i / per_env;
    const int v = int((i % per_env) / k.width), u = int(i % k.width);
    const RayD ray = pixel_ray(a.poses.data() + e * 7, k, u, v);
    const AnalyticShape& s = a.shapes[size_t(e)];
    PixelRef& r = ref[size_t(i)];
    double t0 = 0, t1 = 0;
    if (!testing::ray_box_span(ray.origin, ray.dir, g.origin_m, g.high_m(), 20.0, &t0, &t1))
      continue;
    r.t_end = t1;
    const testing::DenseMarch m =
        testing::dense_march(a.env_field(e), g, ray.origin, ray.dir, t0, t1, h / 8.0, kDeep);
    r.t_zero = m.t_zero;
    r.t_deep = m.t_deep;
    const double t = s.ray_entry(ray.origin, ray.dir);
    if (t < 0.0 || t > t1) continue;
    r.t_true = t;
    const Vec3d hit = ray.origin + ray.dir * t;
    r.cos_incidence = -dot(s.surface_normal(hit), ray.dir);
    if (s.kind == testing::ShapeKind::kSphere) {
      const double delta = 3.0 * h * h / (8.0 * (s.radius - std::sqrt(3.0) * h));
      r.t_inner = AnalyticShape::sphere(s.centre, s.radius - delta).ray_entry(ray.origin, ray.dir);
    }
    if (s.kind == testing::ShapeKind::kBox) {
      const Vec3d q = hit - s.centre;
      const double qs[3] = {q.x, q.y, q.z},
                   hs[3] = {s.half_extent.x, s.half_extent.y, s.half_extent.z};
      const Vec3d nrm = s.surface_normal(hit);
      const double ns[3] = {nrm.x, nrm.y, nrm.z};
      bool interior = true;
      for (int ax = 0; ax < 3; ++ax)
        if (ns[ax] == 0.0 && std::fabs(qs[ax]) > hs[ax] - 4.0 * h) interior = false;
      r.face_interior = interior;
    }
  }

  for (Backend b : testing::backends_under_test())
    for (March march : kMarches) {
      SCOPED_TRACE(std::string(backend_name(b)) + ", " + march_name(march));
      const Rendered out = render_analytic(b, a, config, march);
      expect_well_formed(out, backend_name(b));
      int64_t hits = 0, on_crossing = 0, closed_checked = 0, interior_checked = 0, exhausted = 0;
      double max_err_plane = 0, max_err_face = 0, max_err_sphere = 0;
      for (int64_t i = 0; i < n_rays; ++i) {
        const PixelRef& r = ref[size_t(i)];
        const int64_t e = i / per_env;
        const AnalyticShape& s = a.shapes[size_t(e)];
        const uint8_t st = out.status[size_t(i)];
        const double t = out.depth[size_t(i)];
        ASSERT_TRUE(st == kDepthValid || st == kDepthNoHit || st == kDepthMaxSteps)
            << "ray " << i << " status " << int(st);
        if (st == kDepthMaxSteps) {
          // a ray crawling along a surface just outside the hit threshold: rare, and only grazing
          ++exhausted;
          EXPECT_LT(r.cos_incidence, 0.2) << "ray " << i;
          continue;
        }
        // (1) never past the first crossing, and on it away from grazing
        const double t_stop = st == kDepthValid ? t : r.t_end;
        if (r.t_deep >= 0.0) {
          ASSERT_LE(t_stop, r.t_deep + tol_march) << "env " << e << " ray " << i;
        }
        // surfaces the interpolant must show: the sphere of radius R - delta, the box faces away
        // from their edges (exact there), the half space anywhere in the grid (exact)
        const bool must_hit =
            r.t_true >= 0.0 &&
            ((s.kind == testing::ShapeKind::kSphere && r.t_inner >= 0.0 && r.t_inner < r.t_end) ||
             (s.kind == testing::ShapeKind::kBox && r.face_interior) ||
             (s.kind == testing::ShapeKind::kHalfSpace && r.t_true < r.t_end - 1e-3));
        if (st != kDepthValid) {
          // nothing missed: no real crossing before the ray leaves the grid
          EXPECT_TRUE(r.t_deep < 0.0 || r.t_deep > r.t_end - tol_march) << "ray " << i;
          EXPECT_FALSE(must_hit && r.cos_incidence > 0.2)
              << "missed a surface, ray " << i << " t_true " << r.t_true << " cos "
              << r.cos_incidence << " t_end " << r.t_end;
          continue;
        }
        ++hits;
        const RayD ray =
            pixel_ray(a.poses.data() + e * 7, k, int(i % k.width), int((i % per_env) / k.width));
        const Vec3d p_hit = ray.origin + ray.dir * t;
        const bool crossing = r.t_zero >= 0.0 && std::fabs(t - r.t_zero) <= tol_march;
        if (crossing) {
          ++on_crossing;
        } else {
          // a threshold hit: the interpolant at the hit reads within the threshold
          const double at = testing::trilinear_reference(a.env_field(e), g, p_hit);
          EXPECT_LT(at, hit_m + 1e-5) << "ray " << i;
          EXPECT_GT(at, -1e-5) << "ray " << i;
        }
        // (2) the closed form. Convexity (I f >= f): every hit lies within the threshold of the
        // true surface or inside it; for the sphere, never deeper than delta
        const double f_true = s.signed_distance(p_hit);
        EXPECT_LT(f_true, (crossing ? 0.0 : hit_m) + tau) << "ray " << i;
        if (s.kind == testing::ShapeKind::kSphere) {
          const double delta = 3.0 * h * h / (8.0 * (s.radius - std::sqrt(3.0) * h));
          EXPECT_GT(f_true, -delta - tau) << "sphere ray " << i;
          max_err_sphere = std::max(max_err_sphere, -f_true);
        }
        if (!crossing || r.t_true < 0.0 || r.cos_incidence < 0.2) continue;
        ++closed_checked;
        switch (s.kind) {
          case testing::ShapeKind::kHalfSpace:
            EXPECT_NEAR(t, r.t_true, 2e-5 / r.cos_incidence) << "plane ray " << i;
            max_err_plane = std::max(max_err_plane, std::fabs(t - r.t_true));
            break;
          case testing::ShapeKind::kSphere:
            EXPECT_GE(t, r.t_true - tau) << "sphere ray " << i;
            ASSERT_GE(r.t_inner, 0.0) << "a non-grazing ray misses the inner sphere, ray " << i;
            EXPECT_LE(t, r.t_inner + tau) << "sphere ray " << i;
            break;
          case testing::ShapeKind::kBox:
            EXPECT_GE(t, r.t_true - tau) << "box ray " << i;
            if (r.face_interior) {
              EXPECT_NEAR(t, r.t_true, 2e-5 / r.cos_incidence) << "box face ray " << i;
              max_err_face = std::max(max_err_face, std::fabs(t - r.t_true));
              ++interior_checked;
            }
            break;
        }
      }
      std::printf(
          "%s: %lld rays, %lld hits (%lld on the dense crossing), %lld out of steps, %lld "
          "closed-form checks (%lld box-face interior); max |error| plane %.2e m, box face "
          "%.2e m, sphere (depth inside) %.2e m (bound %.2e m)\n",
          backend_name(b), static_cast<long long>(n_rays), static_cast<long long>(hits),
          static_cast<long long>(on_crossing), static_cast<long long>(exhausted),
          static_cast<long long>(closed_checked), static_cast<long long>(interior_checked),
          max_err_plane, max_err_face, max_err_sphere,
          3.0 * h * h / (8.0 * (1.5 - std::sqrt(3.0) * h)));
      EXPECT_GT(hits, n_rays / 4);
      EXPECT_LT(exhausted, n_rays / 1000);
      EXPECT_GT(on_crossing, hits * 99 / 100);
      EXPECT_GT(closed_checked, n_rays / 3);
      EXPECT_GT(interior_checked, 3000);
      // the sphere bound is not vacuous: the interpolant's surface does sit inside the sphere
      EXPECT_GT(max_err_sphere, 1e-4);
    }
}

TEST(Render, DepthIsRangeTimesTheAxisCosine) {
  const AnalyticBatch a = analytic_batch(analytic_scenes());
  const PinholeIntrinsics k = pinhole_from_hfov(96, 64, 100.0);
  DepthRenderConfig config = single_camera_config(k, 0.0f, 20.0f);
  for (Backend b : testing::backends_under_test()) {
    config.measure = DepthMeasure::kAlongRay;
    const Rendered range = render_analytic(b, a, config);
    config.measure = DepthMeasure::kAlongAxis;
    const Rendered depth = render_analytic(b, a, config);
    expect_well_formed(depth, "depth");
    int64_t compared = 0;
    for (size_t i = 0; i < depth.depth.size(); ++i) {
      const int u = int(i % size_t(k.width)), v = int((i / size_t(k.width)) % size_t(k.height));
      const RayD ray = pixel_ray(a.poses.data(), k, u, v);
      if (range.status[i] != kDepthValid) continue;
      ASSERT_EQ(depth.status[i], kDepthValid) << i;
      EXPECT_NEAR(depth.depth[i], range.depth[i] * ray.axis_cos, 2e-6 * range.depth[i]) << i;
      EXPECT_LE(depth.depth[i], range.depth[i]) << i;
      ++compared;
    }
    EXPECT_GT(compared, int64_t(depth.depth.size() / 3));
  }
}

// ---- batching, determinism, backends
// --------------------------------------------------------------

struct ForestBatch {
  WorldBatch batch;
  std::vector<float> field;
  std::vector<float> poses;
};

ForestBatch forest(Backend b, int64_t count) {
  WorldSpec spec;
  spec.family = Family::kForest;
  spec.seed = 3;
  ForestBatch f{WorldBatch::generate(b, spec, 0, count), {}, {}};
  f.field = f.batch.esdf().to_host();
  f.poses = scenario_start_poses(f.batch);
  return f;
}

DepthRenderConfig noisy_config(int w, int h) {
  DepthRenderConfig c = single_camera_config(pinhole_from_hfov(w, h, 90.0), 0.2f, 20.0f);
  c.noise.sigma_at_zero_m = 0.01f;
  c.noise.sigma_growth_per_m = 0.002f;
  c.noise.dropout_probability = 0.05f;
  c.noise.quantisation_step_m = 0.001f;
  c.noise.seed = 77;
  return c;
}

TEST(Render, AnEnvIsTheSameInABatchOfEightAloneAndRunToRun) {
  for (Backend b : testing::backends_under_test()) {
    SCOPED_TRACE(backend_name(b));
    const ForestBatch f = forest(b, 8);
    const EsdfBatchView v = f.batch.view();
    const DepthRenderConfig c = noisy_config(64, 48);
    const int64_t px = 64 * 48;
    const Rendered all =
        render_on(b, f.field, 8, v.shape, v.resolution_m, v.origin_m, f.poses, c, 0, 5);
    const Rendered again =
        render_on(b, f.field, 8, v.shape, v.resolution_m, v.origin_m, f.poses, c, 0, 5);
    expect_well_formed(all, "batch");
    ASSERT_EQ(std::memcmp(all.depth.data(), again.depth.data(), all.depth.size() * 4), 0);
    ASSERT_EQ(all.status, again.status);
    for (int64_t e = 0; e < 8; ++e) {
      const std::vector<float> one_field(f.field.begin() + e * v.shape.voxels(),
                                         f.field.begin() + (e + 1) * v.shape.voxels());
      const std::vector<float> one_pose(f.poses.begin() + e * 7, f.poses.begin() + (e + 1) * 7);
      const Rendered alone = render_on(b, one_field, 1, v.shape, v.resolution_m, v.origin_m,
                                       one_pose, c, uint64_t(e), 5);
      ASSERT_EQ(std::memcmp(alone.depth.data(), all.depth.data() + e * px, size_t(px) * 4), 0)
          << "env " << e;
      ASSERT_TRUE(std::equal(alone.status.begin(), alone.status.end(), all.status.begin() + e * px))
          << "env " << e;
    }
  }
}

TEST(Render, WorldBatchOverloadKeysNoiseByWorldIndex) {
  for (Backend b : testing::backends_under_test()) {
    WorldSpec spec;
    spec.family = Family::kForest;
    spec.seed = 3;
    const WorldBatch all = WorldBatch::generate(b, spec, 0, 4);
    const WorldBatch third = WorldBatch::generate(b, spec, 2, 1);
    const DepthRenderConfig c = noisy_config(32, 24);
    const std::vector<float> depth_all =
        render_depth(all, buffer_from_host(b, scenario_start_poses(all)), c, 9).to_host();
    const std::vector<float> depth_third =
        render_depth(third, buffer_from_host(b, scenario_start_poses(third)), c, 9).to_host();
    ASSERT_EQ(depth_third.size(), size_t(32 * 24));
    EXPECT_EQ(std::memcmp(depth_third.data(), depth_all.data() + 2 * 32 * 24, 32 * 24 * 4), 0);
  }
}

TEST(Render, CudaEqualsCpuBitForBitEveryKernel) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
  const ForestBatch f = forest(Backend::kCpu, 6);
  const EsdfBatchView v = f.batch.view();
  // sizes that are not multiples of the tile; the second spans several 96-tile chunks
  for (const int width : {61, 203}) {
    DepthRenderConfig c = noisy_config(width, 37);
    c.cameras.push_back(c.cameras[0]);
    c.cameras[1].T_body_camera.rotation = Quat{0.70710678f, 0.0f, 0.0f, 0.70710678f};
    for (March march : kMarches) {
      const Rendered cpu = render_on(Backend::kCpu, f.field, 6, v.shape, v.resolution_m, v.origin_m,
                                     f.poses, c, 0, 1, DepthKernel::kAuto, march);
      // the lanes kernel for rounds of 1, 2 (the default) and 7 steps, refilled at once, and
      // once 16 or all 32 lanes wait
      struct Form {
        DepthKernel kernel;
        int32_t lane_steps, refill_at;
      };
      for (const Form& form :
           {Form{DepthKernel::kPortable, 2, 1}, Form{DepthKernel::kTiled, 2, 1},
            Form{DepthKernel::kChunked, 2, 1}, Form{DepthKernel::kLanes, 1, 1},
            Form{DepthKernel::kLanes, 2, 1}, Form{DepthKernel::kLanes, 7, 1},
            Form{DepthKernel::kLanes, 2, 16}, Form{DepthKernel::kLanes, 3, 32}}) {
        const DepthKernel kernel = form.kernel;
        const int32_t lane_steps = form.lane_steps;
        DepthRenderConfig lc = c;
        lc.lane_steps = lane_steps;
        lc.lane_refill_at = form.refill_at;
        const Rendered gpu = render_on(Backend::kCuda, f.field, 6, v.shape, v.resolution_m,
                                       v.origin_m, f.poses, lc, 0, 1, kernel, march);
        const std::string name = std::to_string(width) + " wide, kernel " +
                                 std::to_string(static_cast<int>(kernel)) + ", lane steps " +
                                 std::to_string(lane_steps) + ", refill at " +
                                 std::to_string(form.refill_at) + ", " + march_name(march);
        ASSERT_EQ(std::memcmp(cpu.depth.data(), gpu.depth.data(), cpu.depth.size() * 4), 0) << name;
        ASSERT_EQ(cpu.status, gpu.status) << name;
        ASSERT_EQ(cpu.samples, gpu.samples) << name;
        ASSERT_EQ(cpu.bound_samples, gpu.bound_samples) << name;
      }
    }
  }
}

// The CUDA kernels fix the grid's form per launch (kernels/trace/esdf_field.h, with_grid_form):
// how grid coordinates are formed (by 1 / resolution for a power of two, else by division) and
// whether the grid is wide along x (its +x corners at an immediate offset). Every form against the
// CPU, which decides per sample: the forest's field at its own 0.5 m and at 0.3 m, and the same
// floats read as grids one voxel along x ((nz, ny * nx, 1), the cameras moved into that plane, so
// that each ray samples where it starts), with and without the one-cell memo, on every CUDA
// kernel; then every tile shape.
TEST(Render, CudaEqualsCpuOnEveryGridForm) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
  const ForestBatch f = forest(Backend::kCpu, 3);
  const EsdfBatchView v = f.batch.view();
  const GridShape thin{1, v.shape.ny * v.shape.nx, v.shape.nz};
  std::vector<float> in_plane = f.poses;
  for (size_t i = 0; i < in_plane.size(); i += 7) in_plane[i] = v.origin_m.x;
  for (const GridShape shape : {v.shape, thin})
    for (const float res : {v.resolution_m, 0.3f})
      for (const bool memo : {false, true}) {
        DepthRenderConfig c = noisy_config(45, 29);
        c.cell_memo = memo;
        const std::vector<float>& poses = shape.nx == 1 ? in_plane : f.poses;
        const Rendered cpu = render_on(Backend::kCpu, f.field, 3, shape, res, v.origin_m, poses, c);
        int64_t sampled = 0;
        for (const uint16_t n : cpu.samples) sampled += n > 0;
        EXPECT_GT(sampled, 100) << "nx " << shape.nx << " res " << res;
        for (const DepthKernel kernel :
             {DepthKernel::kTiled, DepthKernel::kChunked, DepthKernel::kLanes}) {
          const Rendered gpu =
              render_on(Backend::kCuda, f.field, 3, shape, res, v.origin_m, poses, c, 0, 0, kernel);
          const std::string name = "nx " + std::to_string(shape.nx) + ", res " +
                                   std::to_string(res) + (memo ? ", memo" : "") + ", kernel " +
                                   std::to_string(static_cast<int>(kernel));
          ASSERT_EQ(std::memcmp(cpu.depth.data(), gpu.depth.data(), cpu.depth.size() * 4), 0)
              << name;
          ASSERT_EQ(cpu.status, gpu.status) << name;
          ASSERT_EQ(cpu.samples, gpu.samples) << name;
        }
      }
  // every tile shape (DepthRenderConfig::tile_width) of every CUDA kernel: only which rays march
  // together changes, never a pixel
  DepthRenderConfig c = noisy_config(45, 29);
  const Rendered cpu =
      render_on(Backend::kCpu, f.field, 3, v.shape, v.resolution_m, v.origin_m, f.poses, c);
  for (const int32_t blocks : {0, 8, 10}) {  // the tiled kernel compiled for other budgets
    c.blocks_per_sm = blocks;
    const Rendered gpu = render_on(Backend::kCuda, f.field, 3, v.shape, v.resolution_m, v.origin_m,
                                   f.poses, c, 0, 0, DepthKernel::kTiled);
    ASSERT_EQ(std::memcmp(cpu.depth.data(), gpu.depth.data(), cpu.depth.size() * 4), 0) << blocks;
    ASSERT_EQ(cpu.samples, gpu.samples) << blocks;
  }
  c.blocks_per_sm = 0;
  for (const int32_t tile_width : {1, 2, 4, 16, 32})
    for (const DepthKernel kernel :
         {DepthKernel::kTiled, DepthKernel::kChunked, DepthKernel::kLanes}) {
      c.tile_width = tile_width;
      const Rendered gpu = render_on(Backend::kCuda, f.field, 3, v.shape, v.resolution_m,
                                     v.origin_m, f.poses, c, 0, 0, kernel);
      const std::string name = "tile width " + std::to_string(tile_width) + ", kernel " +
                               std::to_string(static_cast<int>(kernel));
      ASSERT_EQ(std::memcmp(cpu.depth.data(), gpu.depth.data(), cpu.depth.size() * 4), 0) << name;
      ASSERT_EQ(cpu.status, gpu.status) << name;
      ASSERT_EQ(cpu.samples, gpu.samples) << name;
    }
}

// A ray advanced a few march steps at a time, as the CUDA lanes kernel runs it, with the field's
// memo state carried from round to round and from ray to ray across worlds, gives the pixel of one
// run straight through, bit for bit: on every march, for rounds of 1 to 7 steps, with a step
// budget that runs out mid-round, and with no hit threshold (the march then stops only where a
// sample reads <= 0, often the first sample of a round: a hit, never "started inside").
TEST(Render, ResumedRaysEqualOneRunStraightThrough) {
  const ForestBatch f = forest(Backend::kCpu, 4);
  const EsdfBatchView v = f.batch.view();
  const CellBounds bounds(Backend::kCpu, v, 1.0f / 16.0f);
  const CornerQuads quads(Backend::kCpu, v);
  const Vec3 lo = grid_centres_low_m(v), hi = grid_centres_high_m(v);
  const int w = 64, h = 48;
  int64_t resumed = 0, out_of_steps = 0, hits = 0;
  for (const auto& [max_steps, threshold] :
       {std::pair<int32_t, bool>{256, true}, {9, true}, {256, false}})
    for (March march : kMarches) {
      DepthRenderConfig c = noisy_config(w, h);
      c.max_steps = max_steps;
      c.solve_surface_cells = march == March::kBoundedSolve;
      DepthRenderParams p = depth_render_params(c, v.resolution_m, 0, 1);
      if (!threshold) p.trace.hit_threshold_m = 0.0f;
      if (march == March::kBounded || march == March::kBoundedSolve) p.bound = bounds.view();
      if (march == March::kExactQuads) p.quads = quads.view();
      // the field the lanes kernel builds for env e each round, the memo's state carried in
      CellMemo carried;
      const auto advance = [&](DepthRay& r, int64_t e, int32_t steps) {
        const auto go = [&](auto field) {
          CellMemo* m = memo_state(field);
          ASSERT_NE(m, nullptr);
          *m = carried;
          depth_ray_advance(r, field, p, steps);
          carried = *m;
        };
        const EsdfEnvField<> exact = esdf_env_field<>(v, e);
        if (p.bound.code && p.solve_surface_cells)
          go(EsdfBoundedField<PlainLoad, PlainByteLoad, true>(exact, p.bound.env(e, v.shape),
                                                              p.bound.quantum_m));
        else if (p.bound.code)
          go(EsdfBoundedField<>(exact, p.bound.env(e, v.shape), p.bound.quantum_m));
        else if (p.quads.quads)
          go(CellMemoOf<EsdfCornerQuadField<PlainQuadLoad>>(
              esdf_corner_quad_field<PlainQuadLoad>(exact, p.quads, e)));
        else
          go(EsdfCellMemoField<>(exact));
      };
      for (const int32_t steps : {1, 2, 7})
        for (int32_t pixel = 0; pixel < w * h; ++pixel)
          for (int64_t e = 0; e < 4; ++e) {  // every ray in another world than the one before
            const int32_t u = pixel % w, vv = pixel / w;
            const float* q = f.poses.data() + e * 7;
            const RigidTransform T = pose_from_floats(q[0], q[1], q[2], q[3], q[4], q[5], q[6]);
            const DepthPixel ref =
                render_depth_pixel_on(esdf_env_field<>(v, e), v.shape, lo, hi, T, p, e, 0, u, vv);
            DepthRay r = depth_ray_begin(lo, hi, T, p, 0, u, vv);
            int32_t rounds = 0;
            while (!r.done) advance(r, e, steps), ++rounds;
            const DepthPixel got = depth_ray_pixel(r, p, e, 0, u, vv);
            const std::string what =
                std::string(march_name(march)) + ", max steps " + std::to_string(max_steps) +
                (threshold ? "" : ", no threshold") + ", rounds of " + std::to_string(steps) +
                ", env " + std::to_string(e) + ", pixel " + std::to_string(pixel);
            ASSERT_EQ(std::memcmp(&got.value_m, &ref.value_m, sizeof(float)), 0) << what;
            ASSERT_EQ(got.status, ref.status) << what;
            ASSERT_EQ(got.samples, ref.samples) << what;
            ASSERT_EQ(got.bound_samples, ref.bound_samples) << what;
            resumed += rounds > 1;
            out_of_steps += ref.status == kDepthMaxSteps;
            hits += ref.status == kDepthValid;
          }
    }
  EXPECT_GT(resumed, int64_t(w * h));  // most rays really were resumed
  EXPECT_GT(out_of_steps, 0);          // some ran out of their 9 steps
  EXPECT_GT(hits, int64_t(w * h));     // and many hit trees
}

// The exact march's one-cell memo (DepthRenderConfig::cell_memo, opt-in) only skips loads of
// corners it holds already: every image, status and sample count is the plain march's, bit for
// bit, on every backend and kernel.
TEST(Render, CellMemoChangesNoBitOfAnImage) {
  const ForestBatch f = forest(Backend::kCpu, 6);
  const EsdfBatchView v = f.batch.view();
  DepthRenderConfig memo = noisy_config(61, 37);
  memo.cameras.push_back(memo.cameras[0]);
  memo.cameras[1].T_body_camera.rotation = Quat{0.70710678f, 0.0f, 0.0f, 0.70710678f};
  ASSERT_FALSE(memo.cell_memo);  // the default
  memo.cell_memo = true;
  DepthRenderConfig plain = memo;
  plain.cell_memo = false;
  const Rendered ref =
      render_on(Backend::kCpu, f.field, 6, v.shape, v.resolution_m, v.origin_m, f.poses, plain);
  int64_t hits = 0;
  for (uint8_t st : ref.status) hits += st == kDepthValid;
  ASSERT_GT(hits, int64_t(ref.status.size() / 10));  // the images see trees
  for (Backend b : testing::backends_under_test()) {
    const std::vector<DepthKernel> kernels =
        b == Backend::kCuda ? std::vector<DepthKernel>{DepthKernel::kPortable, DepthKernel::kTiled,
                                                       DepthKernel::kChunked, DepthKernel::kLanes}
                            : std::vector<DepthKernel>{DepthKernel::kPortable};
    for (DepthKernel kernel : kernels) {
      for (const DepthRenderConfig* c : {&memo, &plain}) {
        const std::string name = std::string(backend_name(b)) + ", kernel " +
                                 std::to_string(static_cast<int>(kernel)) +
                                 (c->cell_memo ? ", memo" : ", plain");
        const Rendered r = render_on(b, f.field, 6, v.shape, v.resolution_m, v.origin_m, f.poses,
                                     *c, 0, 0, kernel);
        ASSERT_EQ(std::memcmp(ref.depth.data(), r.depth.data(), ref.depth.size() * 4), 0) << name;
        ASSERT_EQ(ref.status, r.status) << name;
        ASSERT_EQ(ref.samples, r.samples) << name;
      }
    }
  }
}

// The exact march reading its corners from corner quads gives every image, status and sample
// count of the float field's march, bit for bit, with and without the memo, on every backend and
// kernel: on forest worlds, and on random fields one voxel deep along y or z (whose quads'
// clamped neighbours are then the cells' far corners).
TEST(Render, CornerQuadsChangeNoBitOfAnImage) {
  const ForestBatch f = forest(Backend::kCpu, 6);
  const EsdfBatchView fv = f.batch.view();
  struct FieldScene {
    std::string name;
    std::vector<float> field, poses;
    int64_t n_envs;
    GridShape shape;
    float res;
    Vec3 origin;
  };
  std::vector<FieldScene> scenes{
      {"forest", f.field, f.poses, 6, fv.shape, fv.resolution_m, fv.origin_m}};
  std::mt19937 rng(5);
  for (GridShape s : {GridShape{13, 1, 7}, GridShape{9, 6, 1}, GridShape{1, 5, 4}}) {
    FieldScene sc{
        "random " + std::to_string(s.nx) + "x" + std::to_string(s.ny) + "x" + std::to_string(s.nz),
        std::vector<float>(size_t(2 * s.voxels())),
        {},
        2,
        s,
        0.5f,
        make_vec3(0, 0, 0)};
    for (float& x : sc.field) x = std::uniform_real_distribution<float>(-0.3f, 2.0f)(rng);
    for (int e = 0; e < 2; ++e)  // at the grid's low corner, looking along its diagonal
      for (float x : {-0.2f, -0.1f, -0.3f, 0.9238795f, 0.0f, 0.0f, 0.3826834f})
        sc.poses.push_back(x);
    scenes.push_back(sc);
  }
  DepthRenderConfig memo = noisy_config(61, 37);
  DepthRenderConfig plain = memo;
  plain.cell_memo = false;
  for (const FieldScene& sc : scenes) {
    const Rendered ref =
        render_on(Backend::kCpu, sc.field, sc.n_envs, sc.shape, sc.res, sc.origin, sc.poses, plain);
    int64_t hits = 0;
    for (uint8_t st : ref.status) hits += st == kDepthValid;
    if (sc.name == "forest") {
      ASSERT_GT(hits, int64_t(ref.status.size() / 10));  // the images see trees
    }
    for (Backend b : testing::backends_under_test()) {
      const std::vector<DepthKernel> kernels =
          b == Backend::kCuda
              ? std::vector<DepthKernel>{DepthKernel::kPortable, DepthKernel::kTiled,
                                         DepthKernel::kChunked, DepthKernel::kLanes}
              : std::vector<DepthKernel>{DepthKernel::kPortable};
      for (DepthKernel kernel : kernels)
        for (const DepthRenderConfig* c : {&memo, &plain}) {
          const std::string name = sc.name + ", " + backend_name(b) + ", kernel " +
                                   std::to_string(static_cast<int>(kernel)) +
                                   (c->cell_memo ? ", memo" : ", plain");
          const Rendered r = render_on(b, sc.field, sc.n_envs, sc.shape, sc.res, sc.origin,
                                       sc.poses, *c, 0, 0, kernel, March::kExactQuads);
          ASSERT_EQ(std::memcmp(ref.depth.data(), r.depth.data(), ref.depth.size() * 4), 0) << name;
          ASSERT_EQ(ref.status, r.status) << name;
          ASSERT_EQ(ref.samples, r.samples) << name;
        }
    }
  }
}

// The real ESDF of forest worlds: the trace never passes the interpolant's first crossing, steps
// are almost never exhausted, and some of the image hits trees.
TEST(Render, ForestWorldsNeverPassTheFirstCrossing) {
  const ForestBatch f = forest(Backend::kCpu, 4);
  const EsdfBatchView v = f.batch.view();
  const PinholeIntrinsics k = pinhole_from_hfov(64, 48, 90.0);
  DepthRenderConfig c = single_camera_config(k, 0.0f, 20.0f);
  c.measure = DepthMeasure::kAlongRay;
  const testing::GridFrame g{v.shape.nx, v.shape.ny, v.shape.nz, double(v.resolution_m),
                             to_d(v.origin_m)};
  const double tol = c.probe_voxels * v.resolution_m / 64.0 + 5e-5;
  for (Backend b : testing::backends_under_test())
    for (March march : kMarches) {
      SCOPED_TRACE(march_name(march));
      const Rendered out = render_on(b, f.field, 4, v.shape, v.resolution_m, v.origin_m, f.poses, c,
                                     0, 0, DepthKernel::kAuto, march);
      expect_well_formed(out, backend_name(b));
      int64_t valid = 0, max_steps = 0;
      for (size_t i = 0; i < out.depth.size(); ++i) {
        const int64_t e = int64_t(i) / (64 * 48);
        const RayD ray = pixel_ray(f.poses.data() + e * 7, k, int(i % 64), int((i / 64) % 48));
        double t0 = 0, t1 = 0;
        if (!testing::ray_box_span(ray.origin, ray.dir, g.origin_m, g.high_m(), 20.0, &t0, &t1))
          continue;
        const testing::DenseMarch m =
            testing::dense_march(f.field.data() + e * v.shape.voxels(), g, ray.origin, ray.dir, t0,
                                 t1, v.resolution_m / 16.0, 1e-5);
        const double t_stop = out.status[i] == kDepthValid ? out.depth[i] : t1;
        if (m.t_deep >= 0.0) {
          ASSERT_LE(t_stop, m.t_deep + tol) << backend_name(b) << " ray " << i;
        }
        valid += out.status[i] == kDepthValid;
        max_steps += out.status[i] == kDepthMaxSteps;
      }
      EXPECT_GT(valid, int64_t(out.depth.size() / 2));
      EXPECT_LE(max_steps, int64_t(out.depth.size() / 1000));
    }
}

// ---- edge cases ---------------------------------------------------------------------------------

AnalyticBatch sphere_with_camera(Vec3 eye, Vec3 look_at) {
  return analytic_batch({{AnalyticShape::sphere({0.05, -0.1, 0.15}, 1.5), eye, look_at}});
}

int64_t count_status(const Rendered& r, uint8_t s) {
  return std::count(r.status.begin(), r.status.end(), s);
}

TEST(Render, CameraInsideAnObstacleReadsNoReturnEverywhere) {
  const AnalyticBatch a = sphere_with_camera(make_vec3(0.3f, 0.1f, 0.0f), make_vec3(3, 0, 0));
  const DepthRenderConfig c = single_camera_config(pinhole_from_hfov(40, 30, 90.0), 0.0f, 20.0f);
  for (Backend b : testing::backends_under_test())
    for (March march : kMarches) {
      const Rendered r = render_analytic(b, a, c, march);
      expect_well_formed(r, "inside");
      EXPECT_EQ(count_status(r, kDepthCameraInside), 40 * 30) << march_name(march);
      for (int64_t i = 0; i < 40 * 30; ++i)
        EXPECT_LE(r.samples[size_t(i)] + r.bound_samples[size_t(i)], 1);
    }
}

TEST(Render, CamerasOnTheBoundaryAndOutsideTheGrid) {
  const testing::GridFrame g = analytic_grid();
  const float x_lo = float(g.origin_m.x), x_hi = float(g.high_m().x);
  const Vec3 centre = make_vec3(0.05f, -0.1f, 0.15f);
  DepthRenderConfig c = single_camera_config(pinhole_from_hfov(48, 36, 60.0), 0.0f, 20.0f);
  c.measure = DepthMeasure::kAlongRay;
  const AnalyticShape sphere = AnalyticShape::sphere({0.05, -0.1, 0.15}, 1.5);
  for (Backend b : testing::backends_under_test())
    for (March march : kMarches) {
      SCOPED_TRACE(std::string(backend_name(b)) + ", " + march_name(march));
      // on the low x face looking in, outside the grid looking in: the sphere at its closed form
      for (float x : {x_lo, x_lo - 2.0f}) {
        const AnalyticBatch a = sphere_with_camera(make_vec3(x, -0.1f, 0.15f), centre);
        const Rendered r = render_analytic(b, a, c, march);
        expect_well_formed(r, "looking in");
        const int64_t centre_px = 18 * 48 + 24;
        ASSERT_EQ(r.status[size_t(centre_px)], kDepthValid);
        const RayD ray = pixel_ray(a.poses.data(), c.cameras[0].intrinsics, 24, 18);
        EXPECT_NEAR(r.depth[size_t(centre_px)], sphere.ray_entry(ray.origin, ray.dir), 5e-3);
        EXPECT_GT(count_status(r, kDepthValid), 48 * 36 / 4);
      }
      // on the high x face and outside it, looking out: nothing
      for (float x : {x_hi, x_hi + 1.0f}) {
        const AnalyticBatch a =
            sphere_with_camera(make_vec3(x, 0.0f, 0.0f), make_vec3(x + 5, 0, 0));
        const Rendered r = render_analytic(b, a, c, march);
        expect_well_formed(r, "looking out");
        EXPECT_EQ(count_status(r, kDepthNoHit), 48 * 36) << x;
      }
    }
}

TEST(Render, EnteringTheGridThroughAnObstacleHitsAtTheFace) {
  // the half space z <= -0.8 (tilted) cuts the low x face; a camera outside the grid below the
  // plane (outside the grid: not an obstacle) looking along +x enters the grid inside the solid
  const AnalyticShape plane = AnalyticShape::half_space({0.0, 0.0, 1.0}, -0.8);
  const testing::GridFrame g = analytic_grid();
  const Vec3 eye = make_vec3(float(g.origin_m.x) - 1.0f, 0.0f, -2.0f);
  const AnalyticBatch a = analytic_batch({{plane, eye, eye + make_vec3(1, 0, 0)}});
  DepthRenderConfig c = single_camera_config(pinhole_from_hfov(8, 8, 10.0), 0.0f, 20.0f);
  c.measure = DepthMeasure::kAlongRay;
  for (Backend b : testing::backends_under_test())
    for (March march : kMarches) {
      SCOPED_TRACE(march_name(march));
      const Rendered r = render_analytic(b, a, c, march);
      expect_well_formed(r, "entering");
      for (int64_t i = 0; i < 64; ++i) {
        const RayD ray = pixel_ray(a.poses.data(), c.cameras[0].intrinsics, int(i % 8), int(i / 8));
        ASSERT_EQ(r.status[size_t(i)], kDepthValid) << i;
        EXPECT_NEAR(r.depth[size_t(i)], 1.0 / ray.dir.x, 1e-5) << i;
      }
    }
}

TEST(Render, RangeLimitsStepBudgetAndBadPoses) {
  const Vec3 centre = make_vec3(0.05f, -0.1f, 0.15f);
  AnalyticBatch a = sphere_with_camera(make_vec3(-2.9f, 0.3f, 0.2f), centre);
  const PinholeIntrinsics k = pinhole_from_hfov(40, 30, 60.0);
  for (Backend b : testing::backends_under_test()) {
    SCOPED_TRACE(backend_name(b));
    const Rendered base = render_analytic(b, a, single_camera_config(k, 0.0f, 20.0f));
    float nearest = 100.0f, farthest = 0.0f;
    for (size_t i = 0; i < base.depth.size(); ++i)
      if (base.status[i] == kDepthValid) {
        nearest = std::min(nearest, base.depth[i]);
        farthest = std::max(farthest, base.depth[i]);
      }
    ASSERT_LT(nearest, farthest);
    // min range between the nearest and farthest reading: the near ones become out of range
    const float mid = 0.5f * (nearest + farthest);
    const Rendered near_cut = render_analytic(b, a, single_camera_config(k, mid, 20.0f));
    expect_well_formed(near_cut, "min range");
    for (size_t i = 0; i < base.depth.size(); ++i) {
      if (base.status[i] != kDepthValid) continue;
      if (base.depth[i] < mid) {
        EXPECT_EQ(near_cut.status[i], kDepthOutOfRange) << i;
      }
      if (base.depth[i] > mid) {
        EXPECT_EQ(near_cut.depth[i], base.depth[i]) << i;
      }
    }
    // max range short of the sphere: nothing
    const Rendered short_range = render_analytic(b, a, single_camera_config(k, 0.0f, 1.0f));
    EXPECT_EQ(count_status(short_range, kDepthNoHit), 40 * 30);
    // two march steps cannot reach the sphere from 1.5 m away
    DepthRenderConfig budget = single_camera_config(k, 0.0f, 20.0f);
    budget.max_steps = 2;
    const Rendered starved = render_analytic(b, a, budget);
    expect_well_formed(starved, "max steps");
    EXPECT_GT(count_status(starved, kDepthMaxSteps), 40 * 30 / 4);
    // a NaN pose and a zero quaternion: no return, never NaN
    for (int bad = 0; bad < 2; ++bad) {
      AnalyticBatch broken = a;
      if (bad == 0) broken.poses[1] = std::numeric_limits<float>::quiet_NaN();
      if (bad == 1) std::fill(broken.poses.begin() + 3, broken.poses.end(), 0.0f);
      const Rendered r = render_analytic(b, broken, single_camera_config(k, 0.0f, 20.0f));
      expect_well_formed(r, "bad pose");
      EXPECT_EQ(count_status(r, kDepthBadPose), 40 * 30);
    }
  }
}

TEST(Render, SeveralCamerasAreMountedThroughTheBodyToCameraTransform) {
  const ForestBatch f = forest(Backend::kCpu, 2);
  const EsdfBatchView v = f.batch.view();
  const PinholeIntrinsics k = pinhole_from_hfov(40, 30, 80.0);
  // camera 1: yawed 30 degrees right and 0.3 m forward; the same as a body pose moved and turned
  DepthRenderConfig rig = single_camera_config(k, 0.0f, 20.0f);
  rig.cameras.push_back(rig.cameras[0]);
  const double half = -kPi / 12.0;
  rig.cameras[1].T_body_camera.rotation =
      Quat{float(std::cos(half)), 0.0f, 0.0f, float(std::sin(half))};
  rig.cameras[1].T_body_camera.translation_m = make_vec3(0.3f, 0.0f, 0.0f);
  std::vector<float> moved = f.poses;
  for (int e = 0; e < 2; ++e) {
    float* p = moved.data() + e * 7;
    const Vec3d fwd = rotate_d(p[3], p[4], p[5], p[6], {0.3, 0.0, 0.0});
    p[0] += float(fwd.x), p[1] += float(fwd.y), p[2] += float(fwd.z);
    const double qw = p[3], qx = p[4], qy = p[5], qz = p[6];
    const double cw = std::cos(half), cz = std::sin(half);  // q * q_z(-30 degrees)
    p[3] = float(qw * cw - qz * cz);
    p[4] = float(qx * cw + qy * cz);
    p[5] = float(qy * cw - qx * cz);
    p[6] = float(qz * cw + qw * cz);
  }
  for (Backend b : testing::backends_under_test()) {
    const Rendered both =
        render_on(b, f.field, 2, v.shape, v.resolution_m, v.origin_m, f.poses, rig);
    const DepthRenderConfig one = single_camera_config(k, 0.0f, 20.0f);
    const Rendered front =
        render_on(b, f.field, 2, v.shape, v.resolution_m, v.origin_m, f.poses, one);
    const Rendered side = render_on(b, f.field, 2, v.shape, v.resolution_m, v.origin_m, moved, one);
    ASSERT_EQ(both.depth.size(), size_t(2 * 2 * 40 * 30));  // (N, cams, H, W)
    int64_t close = 0, valid = 0;
    for (int e = 0; e < 2; ++e)
      for (int i = 0; i < 40 * 30; ++i) {
        const size_t cam0 = size_t((e * 2 + 0) * 1200 + i), cam1 = size_t((e * 2 + 1) * 1200 + i);
        EXPECT_EQ(both.depth[cam0], front.depth[size_t(e * 1200 + i)]);  // identity mount: exact
        const float s = side.depth[size_t(e * 1200 + i)];
        if (both.status[cam1] != kDepthValid || s == kDepthNoReturn) continue;
        ++valid;
        close += std::fabs(both.depth[cam1] - s) < 1e-3f;
      }
    EXPECT_GT(valid, 200);
    EXPECT_GT(close, valid * 98 / 100);  // silhouette pixels may flip with float rounding
  }
}

TEST(Render, BadConfigurationsAreRefusedNamingTheField) {
  const auto expect_field = [](const DepthRenderConfig& c, const std::string& field) {
    try {
      validate_depth_config(c);
      ADD_FAILURE() << "accepted; expected an error naming " << field;
    } catch (const InputError& e) {
      EXPECT_EQ(e.field().rfind(field, 0), 0u) << e.what();
    }
  };
  const PinholeIntrinsics k = pinhole_from_hfov(32, 24, 90.0);
  DepthRenderConfig c;
  expect_field(c, "cameras");
  c = single_camera_config(k, 0.0f, 20.0f);
  validate_depth_config(c);
  DepthRenderConfig many = c;
  many.cameras.assign(9, c.cameras[0]);
  expect_field(many, "cameras");
  DepthRenderConfig mixed = c;
  mixed.cameras.push_back(c.cameras[0]);
  mixed.cameras[1].intrinsics = pinhole_from_hfov(16, 24, 90.0);
  expect_field(mixed, "cameras[1]");
  DepthRenderConfig x = c;
  x.cameras[0].max_range_m = 0.0f;
  expect_field(x, "--max-range");
  x = c;
  x.cameras[0].min_range_m = -1.0f;
  expect_field(x, "--min-range");
  x = c;
  x.cameras[0].intrinsics.fx_px = std::numeric_limits<float>::quiet_NaN();
  expect_field(x, "cameras[0].fx/fy");
  x = c;
  x.cameras[0].T_body_camera.rotation = Quat{0.5f, 0.0f, 0.0f, 0.0f};
  expect_field(x, "cameras[0].T_body_camera");
  x = c;
  x.noise.dropout_probability = 1.5f;
  expect_field(x, "--dropout");
  x = c;
  x.noise.sigma_at_zero_m = -0.1f;
  expect_field(x, "--noise-sigma");
  x = c;
  x.noise.quantisation_step_m = std::numeric_limits<float>::infinity();
  expect_field(x, "--quantisation");
  x = c;
  x.max_steps = 0;
  expect_field(x, "max_steps");
  for (const int32_t bad : {0, 65}) {
    x = c;
    x.lane_steps = bad;
    expect_field(x, "lane_steps");
  }
  for (const int32_t bad : {0, 33}) {
    x = c;
    x.lane_refill_at = bad;
    expect_field(x, "lane_refill_at");
  }
  for (const int32_t bad : {0, 3, 6, 64, -8}) {
    x = c;
    x.tile_width = bad;
    expect_field(x, "tile_width");
  }
  for (const int32_t bad : {-1, 1, 7, 11, 33}) {
    x = c;
    x.blocks_per_sm = bad;
    expect_field(x, "blocks_per_sm");
  }
  for (double hfov : {0.0, 180.0, -10.0, 200.0, std::nan("")}) {
    EXPECT_THROW(pinhole_from_hfov(32, 24, hfov), InputError) << hfov;
  }
  EXPECT_THROW(pinhole_from_hfov(0, 24, 90.0), InputError);
  EXPECT_THROW(pinhole_from_hfov(32, 0, 90.0), InputError);
  // the default intrinsics: fx = fy = (W / 2) / tan(hfov / 2), principal point at the centre
  const PinholeIntrinsics k90 = pinhole_from_hfov(64, 48, 90.0);
  EXPECT_FLOAT_EQ(k90.fx_px, 32.0f);
  EXPECT_FLOAT_EQ(k90.fy_px, 32.0f);
  EXPECT_EQ(k90.cx_px, 32.0f);
  EXPECT_EQ(k90.cy_px, 24.0f);
}

}  // namespace
}  // namespace aerobatch
