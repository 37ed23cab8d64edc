#include "tests/support/analytic_scenes.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace aerobatch::testing {

double norm(Vec3d a) { return std::sqrt(dot(a, a)); }

AnalyticShape AnalyticShape::sphere(Vec3d centre, double radius) {
  AnalyticShape s;
  s.kind = ShapeKind::kSphere;
  s.centre = centre;
  s.radius = radius;
  return s;
}

AnalyticShape AnalyticShape::half_space(Vec3d normal, double offset) {
  AnalyticShape s;
  s.kind = ShapeKind::kHalfSpace;
  s.normal = normal * (1.0 / norm(normal));
  s.offset = offset;
  return s;
}

AnalyticShape AnalyticShape::box(Vec3d centre, Vec3d half_extent) {
  AnalyticShape s;
  s.kind = ShapeKind::kBox;
  s.centre = centre;
  s.half_extent = half_extent;
  return s;
}

double AnalyticShape::signed_distance(Vec3d p) const {
  switch (kind) {
    case ShapeKind::kSphere: return norm(p - centre) - radius;
    case ShapeKind::kHalfSpace: return dot(normal, p) - offset;
    case ShapeKind::kBox: {
      // the standard box SDF: outside, distance to the box; inside, minus distance to the nearest
      // face
      const Vec3d q{std::fabs(p.x - centre.x) - half_extent.x,
                    std::fabs(p.y - centre.y) - half_extent.y,
                    std::fabs(p.z - centre.z) - half_extent.z};
      const Vec3d out{std::max(q.x, 0.0), std::max(q.y, 0.0), std::max(q.z, 0.0)};
      return norm(out) + std::min(std::max(q.x, std::max(q.y, q.z)), 0.0);
    }
  }
  return 0.0;
}

double AnalyticShape::ray_entry(Vec3d o, Vec3d d) const {
  if (signed_distance(o) <= 0.0) return -1.0;
  switch (kind) {
    case ShapeKind::kSphere: {
      // |o + t d - c|^2 = r^2, d unit: t^2 + 2 b t + c = 0
      const Vec3d oc = o - centre;
      const double b = dot(oc, d), c = dot(oc, oc) - radius * radius;
      const double disc = b * b - c;
      if (disc < 0.0) return -1.0;
      const double t = -b - std::sqrt(disc);
      return t >= 0.0 ? t : -1.0;
    }
    case ShapeKind::kHalfSpace: {
      const double dn = dot(normal, d);
      if (!(dn < 0.0)) return -1.0;
      return (offset - dot(normal, o)) / dn;
    }
    case ShapeKind::kBox: {
      double t0 = 0.0, t1 = 0.0;
      const Vec3d lo = centre - half_extent, hi = centre + half_extent;
      if (!ray_box_span(o, d, lo, hi, std::numeric_limits<double>::max(), &t0, &t1)) return -1.0;
      return t0;
    }
  }
  return -1.0;
}

Vec3d AnalyticShape::surface_normal(Vec3d p) const {
  switch (kind) {
    case ShapeKind::kSphere: {
      const Vec3d r = p - centre;
      return r * (1.0 / norm(r));
    }
    case ShapeKind::kHalfSpace: return normal;
    case ShapeKind::kBox: {
      // the face whose plane p is nearest to (p on the surface)
      const double ex = std::fabs(std::fabs(p.x - centre.x) - half_extent.x);
      const double ey = std::fabs(std::fabs(p.y - centre.y) - half_extent.y);
      const double ez = std::fabs(std::fabs(p.z - centre.z) - half_extent.z);
      if (ex <= ey && ex <= ez) return {p.x > centre.x ? 1.0 : -1.0, 0.0, 0.0};
      if (ey <= ez) return {0.0, p.y > centre.y ? 1.0 : -1.0, 0.0};
      return {0.0, 0.0, p.z > centre.z ? 1.0 : -1.0};
    }
  }
  return {};
}

Vec3d GridFrame::high_m() const {
  return origin_m + Vec3d{double(nx - 1), double(ny - 1), double(nz - 1)} * resolution_m;
}

std::vector<float> sample_at_centres(const AnalyticShape& shape, const GridFrame& g) {
  std::vector<float> f(size_t(g.voxels()));
  for (int k = 0; k < g.nz; ++k)
    for (int j = 0; j < g.ny; ++j)
      for (int i = 0; i < g.nx; ++i) {
        const Vec3d p = g.origin_m + Vec3d{double(i), double(j), double(k)} * g.resolution_m;
        f[(size_t(k) * g.ny + j) * g.nx + i] = float(shape.signed_distance(p));
      }
  return f;
}

namespace {

// grid coordinate of p on one axis, clamped to [0, n - 1]; i0 in [0, n - 2], weight of i0 + 1
void axis(double p, double origin, double res, int n, int* i0, int* i1, double* w) {
  double g = (p - origin) / res;
  g = std::min(std::max(g, 0.0), double(n - 1));
  if (n == 1) {
    *i0 = *i1 = 0;
    *w = 0.0;
    return;
  }
  int i = int(std::floor(g));
  i = std::min(i, n - 2);
  *i0 = i;
  *i1 = i + 1;
  *w = g - double(i);
}

}  // namespace

double trilinear_reference(const float* field, const GridFrame& g, Vec3d p) {
  int x0, x1, y0, y1, z0, z1;
  double wx, wy, wz;
  axis(p.x, g.origin_m.x, g.resolution_m, g.nx, &x0, &x1, &wx);
  axis(p.y, g.origin_m.y, g.resolution_m, g.ny, &y0, &y1, &wy);
  axis(p.z, g.origin_m.z, g.resolution_m, g.nz, &z0, &z1, &wz);
  const auto at = [&](int i, int j, int k) {
    return double(field[(size_t(k) * g.ny + j) * g.nx + i]);
  };
  // the tensor-product weights, summed corner by corner
  double v = 0.0;
  for (int c = 0; c < 8; ++c) {
    const int i = (c & 1) ? x1 : x0, j = (c & 2) ? y1 : y0, k = (c & 4) ? z1 : z0;
    const double w =
        ((c & 1) ? wx : 1.0 - wx) * ((c & 2) ? wy : 1.0 - wy) * ((c & 4) ? wz : 1.0 - wz);
    v += w * at(i, j, k);
  }
  return v;
}

DenseMarch dense_march(const float* field, const GridFrame& g, Vec3d o, Vec3d d, double t0,
                       double t1, double step_m, double deep_m) {
  DenseMarch r;
  const auto value = [&](double t) { return trilinear_reference(field, g, o + d * t); };
  const auto bisect = [&](double lo, double hi, double level) {
    // value(lo) > level >= value(hi)
    for (int k = 0; k < 80 && hi - lo > 1e-12; ++k) {
      const double mid = 0.5 * (lo + hi);
      if (value(mid) > level)
        lo = mid;
      else
        hi = mid;
    }
    return hi;
  };
  double t_prev = t0, v_prev = value(t0);
  r.value_at_start = v_prev;
  if (v_prev <= 0.0) r.t_zero = t0;
  if (v_prev <= -deep_m) r.t_deep = t0;
  const int64_t n = int64_t(std::ceil((t1 - t0) / step_m));
  for (int64_t s = 1; s <= n && r.t_deep < 0.0; ++s) {
    const double t = s == n ? t1 : t0 + double(s) * step_m;
    const double v = value(t);
    if (r.t_zero < 0.0 && v <= 0.0) r.t_zero = bisect(t_prev, t, 0.0);
    if (r.t_deep < 0.0 && v <= -deep_m) r.t_deep = bisect(t_prev, t, -deep_m);
    t_prev = t;
    v_prev = v;
  }
  return r;
}

bool ray_box_span(Vec3d o, Vec3d d, Vec3d lo, Vec3d hi, double t_max, double* t_begin,
                  double* t_end) {
  double t0 = 0.0, t1 = t_max;
  const double os[3] = {o.x, o.y, o.z}, ds[3] = {d.x, d.y, d.z};
  const double los[3] = {lo.x, lo.y, lo.z}, his[3] = {hi.x, hi.y, hi.z};
  for (int a = 0; a < 3; ++a) {
    if (ds[a] == 0.0) {
      if (os[a] < los[a] || os[a] > his[a]) return false;
      continue;
    }
    double ta = (los[a] - os[a]) / ds[a], tb = (his[a] - os[a]) / ds[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  *t_begin = t0;
  *t_end = t1;
  return t0 <= t1;
}

}  // namespace aerobatch::testing
