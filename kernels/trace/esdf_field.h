// One env's trilinear ESDF as a field functor for sphere_trace: distance only, bit-identical to
// sample_distance() of kernels/esdf/trilinear.h (tests/test_render_trace.cpp checks it point by
// point, inside and outside the grid).
//
// Why not call sample_distance directly: it also forms the gradient (dead code here, but only if
// the compiler proves it), computes eight 64-bit voxel indices per sample, and loads through plain
// pointers. This one shares the axis location (trilinear_detail::locate), addresses the eight
// corners as one base index plus offsets {0, dx} x {0, dy} x {0, dz}, and takes the load as a
// policy, so the CUDA kernel can read through the read-only cache (__ldg) while every float
// operation stays the same, in the same order, as in trilinear.h.
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/esdf/grid.h"
#include "kernels/esdf/trilinear.h"

namespace aerobatch {

struct PlainLoad {
  AB_HD_INLINE float operator()(const float* p) const { return *p; }
};

template <class Load = PlainLoad>
struct EsdfEnvField {
  const float* distance_m = nullptr;  // this env's (nz, ny, nx) field
  GridShape shape;
  float resolution_m = 0.0f;
  Vec3 origin_m;

  AB_HD_INLINE float operator()(Vec3 p) const {
    using trilinear_detail::Axis;
    const Axis ax = trilinear_detail::locate(p.x, origin_m.x, resolution_m, shape.nx);
    const Axis ay = trilinear_detail::locate(p.y, origin_m.y, resolution_m, shape.ny);
    const Axis az = trilinear_detail::locate(p.z, origin_m.z, resolution_m, shape.nz);
    const int64_t row = int64_t(shape.nx);
    const int64_t plane = row * shape.ny;
    const float* c = distance_m + shape.index(ax.i0, ay.i0, az.i0);
    const int64_t dx = ax.i1 - ax.i0, dy = (ay.i1 - ay.i0) * row, dz = (az.i1 - az.i0) * plane;
    const Load load;
    const float c000 = load(c), c100 = load(c + dx);
    const float c010 = load(c + dy), c110 = load(c + dy + dx);
    const float c001 = load(c + dz), c101 = load(c + dz + dx);
    const float c011 = load(c + dz + dy), c111 = load(c + dz + dy + dx);
    const float wx = ax.w, wy = ay.w, wz = az.w;
    // along x first, then y, then z: trilinear.h's order
    const float c00 = c000 + (c100 - c000) * wx, c10 = c010 + (c110 - c010) * wx;
    const float c01 = c001 + (c101 - c001) * wx, c11 = c011 + (c111 - c011) * wx;
    const float c0 = c00 + (c10 - c00) * wy, c1 = c01 + (c11 - c01) * wy;
    return c0 + (c1 - c0) * wz;
  }
};

template <class Load = PlainLoad>
AB_HD_INLINE EsdfEnvField<Load> esdf_env_field(const EsdfBatchView& v, int64_t env) {
  EsdfEnvField<Load> f;
  f.distance_m = v.env(env);
  f.shape = v.shape;
  f.resolution_m = v.resolution_m;
  f.origin_m = v.origin_m;
  return f;
}

// The box of voxel centres, where the interpolant is defined without clamping: the grid is the
// world, so rays end where they leave it (README "Conventions": nothing outside is an obstacle).
AB_HD_INLINE Vec3 grid_centres_low_m(const EsdfBatchView& v) { return v.origin_m; }
AB_HD_INLINE Vec3 grid_centres_high_m(const EsdfBatchView& v) {
  return v.origin_m + make_vec3(float(v.shape.nx - 1), float(v.shape.ny - 1),
                                float(v.shape.nz - 1)) *
                          v.resolution_m;
}

}  // namespace aerobatch
