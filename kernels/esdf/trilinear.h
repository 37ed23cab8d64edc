// Trilinear interpolation of a signed distance field and its analytic gradient.
//
// Outside the grid: a point is clamped to the box of voxel centres before sampling, so the field
// is extended by its boundary values and the gradient across a clamped axis is 0. (Nothing outside
// the grid is an obstacle; see README "Conventions".)
//
// Each partial derivative is a convex combination of neighbour differences, each at most one voxel
// in magnitude, so |gradient| <= sqrt(3): what makes a slack / sqrt(3) sphere-tracing stride sound.
#pragma once

#include <cmath>

#include "kernels/core/host_device.h"
#include "kernels/esdf/grid.h"

namespace aerobatch {

struct DistanceSample {
  float distance_m = 0.0f;
  Vec3 gradient;  // d distance / d position (dimensionless)
};

namespace trilinear_detail {

struct Axis {
  int32_t i0, i1;  // the two voxel indices that bracket the point
  float w;         // weight of i1
  bool clamped;    // outside the centres' span: the field is flat along this axis
};

// a < b ? a : b for a and b not NaN: on the GPU fminf, one FMNMX (nvcc keeps the comparison as a
// compare and a select); on the CPU the comparison, which compiles to one minss
AB_HD_INLINE float min_of_numbers(float a, float b) {
#if defined(__CUDA_ARCH__)
  return fminf(a, b);
#else
  return a < b ? a : b;
#endif
}

// g: the point in grid units along the axis, (p - origin) / resolution. Written for the few
// instructions a sphere-tracing step can spend on it: after the clamps g is a float in
// [0, n - 1] (NaN mapped to 0), so truncation is its floor, one min keeps i0 <= n - 2, and the
// weight needs no case for n = 1 (where g = 0 and i0 = 0, so it is 0).
AB_HD_INLINE Axis locate_grid(float g, int32_t n) {
  Axis a;
  const float last = float(n - 1);
  a.clamped = !(g > 0.0f && g < last);
  g = g > 0.0f ? g : 0.0f;  // also maps NaN to 0
  g = min_of_numbers(g, last);
  const int32_t top = n - 2 > 0 ? n - 2 : 0;
  const int32_t i0 = int32_t(g) < top ? int32_t(g) : top;
  a.i0 = i0;
  a.i1 = n > 1 ? i0 + 1 : 0;
  a.w = g - float(i0);
  return a;
}

AB_HD_INLINE Axis locate(float p_m, float origin_m, float resolution_m, int32_t n) {
  return locate_grid((p_m - origin_m) / resolution_m, n);
}

}  // namespace trilinear_detail

AB_HD_INLINE DistanceSample sample_distance_gradient(const EsdfBatchView& v, int64_t env, Vec3 p) {
  using trilinear_detail::Axis;
  const GridShape s = v.shape;
  const Axis ax = trilinear_detail::locate(p.x, v.origin_m.x, v.resolution_m, s.nx);
  const Axis ay = trilinear_detail::locate(p.y, v.origin_m.y, v.resolution_m, s.ny);
  const Axis az = trilinear_detail::locate(p.z, v.origin_m.z, v.resolution_m, s.nz);
  const float* d = v.env(env);
  const float c000 = d[s.index(ax.i0, ay.i0, az.i0)], c100 = d[s.index(ax.i1, ay.i0, az.i0)];
  const float c010 = d[s.index(ax.i0, ay.i1, az.i0)], c110 = d[s.index(ax.i1, ay.i1, az.i0)];
  const float c001 = d[s.index(ax.i0, ay.i0, az.i1)], c101 = d[s.index(ax.i1, ay.i0, az.i1)];
  const float c011 = d[s.index(ax.i0, ay.i1, az.i1)], c111 = d[s.index(ax.i1, ay.i1, az.i1)];
  const float wx = ax.w, wy = ay.w, wz = az.w;
  // along x first, then y, then z
  const float c00 = c000 + (c100 - c000) * wx, c10 = c010 + (c110 - c010) * wx;
  const float c01 = c001 + (c101 - c001) * wx, c11 = c011 + (c111 - c011) * wx;
  const float c0 = c00 + (c10 - c00) * wy, c1 = c01 + (c11 - c01) * wy;
  DistanceSample out;
  out.distance_m = c0 + (c1 - c0) * wz;
  // analytic partial derivatives of the same interpolant, per metre
  const float inv_res = 1.0f / v.resolution_m;
  const float dx0 = (c100 - c000) + ((c110 - c010) - (c100 - c000)) * wy;
  const float dx1 = (c101 - c001) + ((c111 - c011) - (c101 - c001)) * wy;
  const float gx = (dx0 + (dx1 - dx0) * wz) * inv_res;
  const float gy = ((c10 - c00) + ((c11 - c01) - (c10 - c00)) * wz) * inv_res;
  const float gz = (c1 - c0) * inv_res;
  out.gradient = make_vec3(ax.clamped ? 0.0f : gx, ay.clamped ? 0.0f : gy, az.clamped ? 0.0f : gz);
  return out;
}

AB_HD_INLINE float sample_distance(const EsdfBatchView& v, int64_t env, Vec3 p) {
  return sample_distance_gradient(v, env, p).distance_m;
}

}  // namespace aerobatch
