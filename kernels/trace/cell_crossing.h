// The first zero crossing of the trilinear interpolant along a ray inside one cell, solved in
// registers from the cell's eight corners: no further field reads, and no hit threshold.
//
// Inside a cell the interpolant is f(u, v, w) = k0 + k1 u + k2 v + k3 w + k4 uv + k5 uw + k6 vw
// + k7 uvw in the cell's coordinates (u, v, w in [0, 1]), and along a ray u, v, w are linear in
// t, so f(s) = D + C s + B s^2 + A s^3 with s = t - t0 (Marmitt et al., "Fast and accurate
// ray-voxel intersection techniques for iso-surface ray tracing", 2004). Its critical points (the
// roots of the quadratic f') split [0, h] into at most three monotone pieces; the first piece whose
// far end reads <= 0 holds the first crossing. kIterations (10) bisections leave a bracket of
// 1/1024 of the segment and a secant step inside it the crossing (its error is of the order of
// the bracket squared times f''/f': under a micrometre on a 0.5 m voxel where the ray meets the
// surface at all steeply; 16 bisections changed no test and cost 5 % of the CPU's render time).
// Everything is + - * / and sqrt, so CPU and GPU give the same bits. Values come from the
// polynomial, not from the renderer's seven lerps: they agree to float rounding of the corners
// (about 1e-7 m), so a surface grazed to within that may be seen by one and missed by the other.
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/trace/sign_bracket.h"

namespace aerobatch {

struct CellCrossing {
  bool found = false;
  float s = 0.0f;  // from the segment's start: the crossing, where found
};

namespace cell_crossing_detail {

struct Cubic {
  float a, b, c, d;  // a s^3 + b s^2 + c s + d
  AB_HD_INLINE float operator()(float s) const { return d + s * (c + s * (b + s * a)); }
};

}  // namespace cell_crossing_detail

// corners: c000, c100, c010, c110, c001, c101, c011, c111 (x fastest, as EsdfEnvField loads
// them); the ray enters at (u0, v0, w0) in cell units and moves (du, dv, dw) per metre of s, for
// s in [0, h].
AB_HD_INLINE CellCrossing first_crossing_in_cell(const float* c, float u0, float v0, float w0,
                                                 float du, float dv, float dw, float h) {
  constexpr int32_t kIterations = 10;
  const float k0 = c[0], k1 = c[1] - c[0], k2 = c[2] - c[0], k3 = c[4] - c[0];
  const float k4 = (c[3] - c[1]) - (c[2] - c[0]);
  const float k5 = (c[5] - c[1]) - (c[4] - c[0]);
  const float k6 = (c[6] - c[2]) - (c[4] - c[0]);
  const float k7 = ((c[7] - c[6]) - (c[5] - c[4])) - ((c[3] - c[2]) - (c[1] - c[0]));
  cell_crossing_detail::Cubic f;
  f.d = k0 + k1 * u0 + k2 * v0 + k3 * w0 + k4 * (u0 * v0) + k5 * (u0 * w0) + k6 * (v0 * w0) +
        k7 * (u0 * v0 * w0);
  f.c = k1 * du + k2 * dv + k3 * dw + k4 * (u0 * dv + v0 * du) + k5 * (u0 * dw + w0 * du) +
        k6 * (v0 * dw + w0 * dv) + k7 * (u0 * v0 * dw + u0 * w0 * dv + v0 * w0 * du);
  f.b = k4 * (du * dv) + k5 * (du * dw) + k6 * (dv * dw) +
        k7 * (u0 * dv * dw + v0 * du * dw + w0 * du * dv);
  f.a = k7 * (du * dv * dw);
  CellCrossing out;
  if (!(f.d > 0.0f)) {  // at (or inside) the surface already
    out.found = true;
    return out;
  }
  // the critical points in (0, h), ascending: f' = 3a s^2 + 2b s + c (two scalars rather than an
  // array, which the GPU would keep in local memory)
  float e0 = h, e1 = h;
  int32_t ne = 0;
  const float qa = 3.0f * f.a, qb = 2.0f * f.b;
  if (qa != 0.0f) {
    const float disc = qb * qb - 4.0f * qa * f.c;
    if (disc >= 0.0f) {
      // the two roots without cancellation: q = -(qb + sign(qb) sqrt(disc)) / 2
      const float sq = sqrtf(disc);
      const float q = -0.5f * (qb >= 0.0f ? qb + sq : qb - sq);
      float r0 = q / qa, r1 = q != 0.0f ? f.c / q : r0;
      if (r1 < r0) {
        const float t = r0;
        r0 = r1;
        r1 = t;
      }
      if (r0 > 0.0f && r0 < h) e0 = r0, ne = 1;
      if (r1 > 0.0f && r1 < h && r1 != r0) {
        if (ne == 0)
          e0 = r1;
        else
          e1 = r1;
        ++ne;
      }
    }
  } else if (qb != 0.0f) {
    const float r = -f.c / qb;
    if (r > 0.0f && r < h) e0 = r, ne = 1;
  }
  // the monotone pieces in order; the first whose end reads <= 0 holds the crossing
  SignBracket b{0.0f, f.d, 0.0f, f.d};
  for (int32_t i = 0; i <= ne; ++i) {
    const float hi = i == 0 ? e0 : (i == 1 ? e1 : h);  // e0, e1 are h past the last
    if (!b.take(hi, f(hi))) continue;
    b.bisect(f, kIterations);
    out.found = true;
    out.s = b.secant();
    return out;
  }
  return out;
}

}  // namespace aerobatch
