// Analytic scenes as ESDF worlds, and an independent reference for tracing them: closed-form
// signed distances and ray intersections of a sphere, a half space and a box (in double), a grid
// filled with the closed form at voxel centres, a double-precision trilinear interpolant of such
// a grid, and a dense march along a ray for the interpolant's first zero crossing. Shares no code
// with the renderer (kernels/trace, kernels/render).
#pragma once

#include <cstdint>
#include <vector>

namespace aerobatch::testing {

struct Vec3d {
  double x = 0.0, y = 0.0, z = 0.0;
};
inline Vec3d operator+(Vec3d a, Vec3d b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3d operator-(Vec3d a, Vec3d b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3d operator*(Vec3d a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline double dot(Vec3d a, Vec3d b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
double norm(Vec3d a);

enum class ShapeKind { kSphere, kHalfSpace, kBox };

// Solid shapes; the signed distance is positive outside (free space), negative inside.
struct AnalyticShape {
  ShapeKind kind = ShapeKind::kSphere;
  Vec3d centre;       // sphere and box centre
  double radius = 0;  // sphere
  Vec3d half_extent;  // box
  Vec3d normal;       // half space {p : dot(normal, p) <= offset}, normal unit, pointing out
  double offset = 0;

  static AnalyticShape sphere(Vec3d centre, double radius);
  static AnalyticShape half_space(Vec3d normal, double offset);  // normal is normalised here
  static AnalyticShape box(Vec3d centre, Vec3d half_extent);

  double signed_distance(Vec3d p) const;
  // The smallest t >= 0 where o + t d (d unit) meets the surface from outside, or -1 when the ray
  // never does (or starts inside).
  double ray_entry(Vec3d o, Vec3d d) const;
  // The outward unit normal at a surface point (for incidence angles).
  Vec3d surface_normal(Vec3d p) const;
};

struct GridFrame {
  int nx = 0, ny = 0, nz = 0;
  double resolution_m = 0.0;
  Vec3d origin_m;  // centre of voxel (0, 0, 0)
  int64_t voxels() const { return int64_t(nx) * ny * nz; }
  Vec3d high_m() const;  // centre of the last voxel
};

// (nz, ny, nx) floats: the closed-form signed distance at each voxel centre, rounded once.
std::vector<float> sample_at_centres(const AnalyticShape& shape, const GridFrame& g);

// The trilinear interpolant of `field` (one env, (nz, ny, nx)) at p, in double; p is clamped to
// the box of voxel centres first (README "Conventions").
double trilinear_reference(const float* field, const GridFrame& g, Vec3d p);

struct DenseMarch {
  double t_zero = -1.0;  // first t with value <= 0 (bisected to 1e-12 m), -1 if none
  double t_deep = -1.0;  // first t with value <= -deep_m (bisected), -1 if none
  double value_at_start = 0.0;
};

// Samples the interpolant along o + t d, t in [t0, t1], every step_m (and at t1), and bisects
// each first sign change it finds (value <= 0, and value <= -deep_m).
DenseMarch dense_march(const float* field, const GridFrame& g, Vec3d o, Vec3d d, double t0,
                       double t1, double step_m, double deep_m);

// [t_begin, t_end] of t >= 0 with o + t d inside the closed box [lo, hi] (slab method in double);
// false when empty.
bool ray_box_span(Vec3d o, Vec3d d, Vec3d lo, Vec3d hi, double t_max, double* t_begin,
                  double* t_end);

}  // namespace aerobatch::testing
