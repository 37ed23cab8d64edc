// One edge checked by rounds of independent samples (EdgeCheckParams::probe_points): the same
// guarantee as check_edge (planners/edge_trace.h), with the verdict in fewer dependent rounds.
//
// Why. The sequential march takes 4.3 samples an edge on dense forests, each waiting for the one
// before it: a chain of memory round trips. A sample with slack s certifies the whole stretch
// t +- s / L of the edge (L the per-direction gradient bound, edge_trace.h), behind it as well as
// ahead. So a round samples P points at once, whose loads are independent: the end h of the
// certified prefix [0, h), and P - 1 points spread evenly over the gap [h, g) up to the nearest
// certified stretch past h (the island [g, g2); g = length with none). Then h grows through every
// stretch that reaches it, and the nearest stretch left past it becomes the island. On 200,000
// random edges <= 2 m over dense forests (a CPU count, 2026-12-25): 1.98 rounds and 3.97 samples an
// edge with P = 2, 1.60 and 4.80 with P = 3, against 4.30 and 4.30 for the march (4 a round
// was slower than 3 on either backend: bench/RESULTS.md, session 29).
//
// The verdict comes first. Any sample below kEdgeMinSlackM ends the check: blocked, as a march
// sample there would (the point lies on the edge). Free: h reached the far end. Blocked after the
// step budget: P samples would take more than max_steps in all. So a verdict differs from the
// march's only where one of them stops at the 1 mm threshold or its budget and the other passes
// (grazing edges): a free verdict keeps the march's guarantee either way.
//
// free_length_m of a blocked edge is the certified prefix h (from the canonical first endpoint,
// converted to the caller's `a` as in edge_trace.h): all of it is free, but the obstacle may lie
// anywhere past it, not within 1 mm as after the march. Free edges: the length, as there.
//
// With a cell-slope field (kernels/trace/cell_slope.h, EdgeCheckParams::cell_slope) every sample
// certifies ahead of it by the cell-slope stride instead (never less; behind it by the plain
// bound): 1.57 rounds, 3.15 samples and 2.33 cells loaded an edge with P = 2 through the memo in
// the count above (the slope on the h sample alone: 1.73, 3.47, 2.43).
//
// Direction independence: the rounds run from the canonical first endpoint (edge_trace_begin), so
// the verdict, the samples and the prefix are functions of the unordered pair. Float rounding: a
// stretch's ends are rounded like the march's t + stride (up to an ulp of t), and d~ itself is
// within about 1e-6 m of the exact interpolant (edge_trace.h).
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/core/vec3.h"
#include "planners/edge_trace.h"

namespace aerobatch {

// The round sizes offered (EdgeCheckParams::probe_points)
constexpr int32_t kEdgeProbeMinPoints = 2;
constexpr int32_t kEdgeProbeMaxPoints = 3;

// One edge's rounds as a resumable state (the CUDA lanes advance it a few rounds at a time, with
// the same results as one run straight through: each round depends only on h and the island).
struct EdgeProbeTrace {
  Vec3 p0, dir;  // from the canonical first endpoint
  float length_m = 0.0f;
  float inv_lipschitz = 0.0f;
  float h_m = 0.0f;                              // [0, h) certified free
  float island_lo_m = 0.0f, island_hi_m = 0.0f;  // [lo, hi) certified; lo = length: none
  bool swapped = false, done = false;
  EdgeCheckResult result;  // final once done
};

AB_HD_INLINE EdgeProbeTrace edge_probe_begin(Vec3 a, Vec3 b) {
  const EdgeTrace t = edge_trace_begin(a, b);
  EdgeProbeTrace e;
  e.p0 = t.p0;
  e.dir = t.dir;
  e.length_m = t.length_m;
  e.inv_lipschitz = t.inv_lipschitz;
  e.swapped = t.swapped;
  e.island_lo_m = e.island_hi_m = t.length_m;
  return e;
}

namespace edge_probe_detail {

// j / P for the points of a round, as floats (the same on every backend)
template <int P>
AB_HD_INLINE float fraction(int j) {
  return float(j) / float(P);
}

AB_HD_INLINE void finish(EdgeProbeTrace& e, bool free) {
  EdgeCheckResult& out = e.result;
  e.done = true;
  out.free = free;
  if (free) {
    out.free_length_m = e.length_m;
    return;
  }
  const float h = e.h_m < e.length_m ? e.h_m : e.length_m;
  out.free_length_m = e.swapped ? e.length_m - h : h;
}

}  // namespace edge_probe_detail

// Up to `rounds` more rounds of P samples of e, of a check allowed max_steps samples in all;
// clearance_m and max_steps the same on every call
template <int P, class Field>
AB_HD_INLINE void edge_probe_advance(EdgeProbeTrace& e, const Field& field, float clearance_m,
                                     int32_t max_steps, int32_t rounds) {
  static_assert(P >= kEdgeProbeMinPoints && P <= kEdgeProbeMaxPoints, "2 or 3 points a round");
  using namespace edge_probe_detail;
  constexpr bool kSlope = sphere_trace_detail::HasSlopeSample<Field>::value;
  const edge_trace_detail::SlackField<Field> slack{field, clearance_m};
  EdgeCheckResult& out = e.result;
  if (!(e.length_m > 0.0f)) {  // a point: one sample decides, as in check_edge
    out = edge_trace_detail::point_result(slack(e.p0));
    e.done = true;
    return;
  }
  for (int32_t round = 0; round < rounds; ++round) {
    if (out.samples + P > max_steps) {  // the budget: blocked, as an exhausted march
      finish(e, false);
      return;
    }
    // P independent samples: h, then P - 1 over the gap up to the island
    const float h = e.h_m, span = e.island_lo_m - h;
    float t[P], s[P];
    for (int j = 0; j < P; ++j) t[j] = j == 0 ? h : h + span * fraction<P>(j);
    // how far ahead of t[j] its sample certifies: by the cell-slope stride where the field has one
    float ahead[P];
    for (int j = 0; j < P; ++j) {
      const Vec3 at = e.p0 + e.dir * t[j];
      if constexpr (kSlope) {
        const CellSlope c = slack.slope_sample(at, slack.slope_ray(e.dir));
        s[j] = c.value_m;
        ahead[j] = s[j] >= kEdgeMinSlackM
                       ? sphere_trace_detail::slope_stride(s[j], c.slope, c.exit_m, e.inv_lipschitz)
                       : 0.0f;
      } else {
        s[j] = slack(at);
        ahead[j] = s[j] * e.inv_lipschitz;
      }
    }
    out.samples += P;
    bool blocked = false;
    for (int j = 0; j < P; ++j) blocked = blocked || !(s[j] >= kEdgeMinSlackM);
    if (blocked) {
      finish(e, false);
      return;
    }
    // the certified stretches, the island last
    float lo[P + 1], hi[P + 1];
    for (int j = 0; j < P; ++j) {
      lo[j] = t[j] - s[j] * e.inv_lipschitz;
      hi[j] = t[j] + ahead[j];
    }
    lo[P] = e.island_lo_m;
    hi[P] = e.island_hi_m;
    // h through every stretch that reaches it (P + 1 passes: any chain of them)
    float g = h;
    for (int pass = 0; pass <= P; ++pass)
      for (int q = 0; q <= P; ++q)
        if (lo[q] <= g && hi[q] > g) g = hi[q];
    e.h_m = g;
    if (!(g < e.length_m)) {
      finish(e, true);
      return;
    }
    // the island: the stretch left past h that begins nearest (before the far end), with those
    // that overlap it; none (lo = hi = length) where no stretch begins before the far end
    float ilo = e.length_m, ihi = e.length_m;
    for (int q = 0; q <= P; ++q)
      if (lo[q] > g && lo[q] < ilo) ilo = lo[q], ihi = hi[q];
    for (int pass = 0; pass < P; ++pass)
      for (int q = 0; q <= P; ++q)
        if (lo[q] > g && lo[q] <= ihi && hi[q] > ihi) ihi = hi[q];
    e.island_lo_m = ilo;
    e.island_hi_m = ihi;
  }
}

// Checks the segment a-b by rounds of P samples: check_edge's guarantee, the verdict first
template <int P, class Field>
AB_HD_INLINE EdgeCheckResult check_edge_probed(const Field& field, Vec3 a, Vec3 b,
                                               float clearance_m, int32_t max_steps) {
  EdgeProbeTrace e = edge_probe_begin(a, b);
  edge_probe_advance<P>(e, field, clearance_m, max_steps, max_steps);
  return e.result;
}

}  // namespace aerobatch
