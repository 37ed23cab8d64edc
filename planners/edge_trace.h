// One planner edge checked against one env's ESDF: the AB_HD per-edge function that the batched
// edge checker (planners/edge_check.h) and the planners (planners/rrt_kernel.h) both call.
//
// What "free" guarantees. The check sphere-traces the slack field phi(p) = d~(p) - clearance_m
// along the segment, where d~ is the trilinear interpolant of the half-voxel-shifted ESDF
// (kernels/trace/esdf_field.h, bit-identical to kernels/esdf/trilinear.h) and clearance_m =
// robot radius + margin. Each partial derivative of d~ is at most 1 in magnitude, so along a unit
// direction |d phi / dt| <= |dx| + |dy| + |dz| and the stride slack * inv_l1_lipschitz(dir)
// (kernels/trace/sphere_trace.h, never longer than the exact bound) cannot step over a point with
// phi <= 0. A free edge therefore has d~ > clearance_m on the whole closed segment (up to float
// rounding of d~ itself, about 1e-6 m on these grids):
//   * sound against the interpolant, always;
//   * sound against the voxel obstacle set (the union of occupied voxel cubes, robot a ball of
//     the robot radius) when margin >= 0.26 voxel, since d~ reads at most about 0.26 voxel more
//     than the true distance to that set (FACTS.md, ARCHITECTURE.md "Soundness contract").
// "Blocked" is conservative: the trace stops and reports blocked where phi < kEdgeMinSlackM
// (1e-3 m: near-tangent edges would otherwise take unboundedly many strides) or after max_steps
// samples without reaching the far endpoint (step budget exhausted => blocked).
//
// Direction independence. The endpoints are first put in a canonical order (lexicographic on the
// IEEE bit patterns of x, then y, then z, compared as unsigned integers), and the trace always
// runs from the canonical first endpoint, so the verdict, the sample count and the blocking point
// are functions of the unordered pair {a, b}.
//
// free_length_m, measured from the caller's first endpoint `a`:
//   free edge:    |b - a| (the whole edge);
//   blocked edge: the distance from `a` to the blocking point the canonical trace stopped at (the
//                 same physical point whichever order the endpoints are given in). When `a` is the
//                 canonical first endpoint, all of [a, blocking point) is certified free; when it
//                 is not, the certified part is the stretch from the blocking point to b, and
//                 free_length_m is only where the trace stopped (no certification toward a).
//   A blocked edge whose canonical first endpoint is itself in violation reports the distance
//   from a to that endpoint (0 or |b - a|).
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/core/sampling.h"
#include "kernels/core/vec3.h"
#include "kernels/trace/cell_bound.h"
#include "kernels/trace/esdf_field.h"
#include "kernels/trace/sphere_trace.h"

namespace aerobatch {

constexpr float kEdgeMinSlackM = 1e-3f;
constexpr int32_t kEdgeDefaultMaxSteps = 512;

struct EdgeCheckResult {
  bool free = false;
  float free_length_m = 0.0f;
  int32_t samples = 0;        // field evaluations (distance queries)
  int32_t bound_samples = 0;  // march steps on a bounded field's bound
};

namespace edge_trace_detail {

// true when a comes after b in the canonical order
AB_HD_INLINE bool after(Vec3 a, Vec3 b) {
  using sampling_detail::float_to_bits;
  const uint32_t ax = float_to_bits(a.x), bx = float_to_bits(b.x);
  if (ax != bx) return ax > bx;
  const uint32_t ay = float_to_bits(a.y), by = float_to_bits(b.y);
  if (ay != by) return ay > by;
  return float_to_bits(a.z) > float_to_bits(b.z);
}

// The field by reference: a field with a memo (CellMemoOf) leaves its state in the caller's object,
// which the edge checker's refilling lanes carry to the trace's next round.
template <class Field, bool kBounded = sphere_trace_detail::HasMarchSample<Field>::value,
          bool kSlope = sphere_trace_detail::HasSlopeSample<Field>::value>
struct SlackField {
  const Field& field;
  float clearance_m;
  AB_HD_INLINE float operator()(Vec3 p) const { return field(p) - clearance_m; }
};

// A cell-slope field's slope is the slack's: the clearance is a constant
template <class Field>
struct SlackField<Field, false, true> {
  const Field& field;
  float clearance_m;
  AB_HD_INLINE float operator()(Vec3 p) const { return field(p) - clearance_m; }
  AB_HD_INLINE CellSlopeRay slope_ray(Vec3 dir) const { return field.slope_ray(dir); }
  AB_HD_INLINE CellSlope slope_sample(Vec3 p, const CellSlopeRay& r) const {
    CellSlope s = field.slope_sample(p, r);
    s.value_m = s.value_m - clearance_m;
    return s;
  }
};

// A bounded field's bound minus the clearance is a bound of the slack (kernels/trace/cell_bound.h)
template <class Field>
struct SlackField<Field, true, false> {
  const Field& field;
  float clearance_m;
  AB_HD_INLINE float operator()(Vec3 p) const { return field(p) - clearance_m; }
  AB_HD_INLINE MarchSample march_sample(Vec3 p, Vec3 inv_dir, float switch_m) const {
    MarchSample s = field.march_sample(p, inv_dir, switch_m + clearance_m);
    s.value_m = s.value_m - clearance_m;
    // the cell's bound as a bound of the slack: none where it is below the clearance
    s.bound_m = s.bound_m - clearance_m;
    if (!(s.bound_m > 0.0f)) s.bound_m = 0.0f, s.reach_m = 0.0f;
    return s;
  }
};

// The result for an edge of length 0 whose one sample read slack s
AB_HD_INLINE EdgeCheckResult point_result(float s) {
  EdgeCheckResult r;
  r.samples = 1;
  r.free = s >= kEdgeMinSlackM;
  r.free_length_m = 0.0f;
  return r;
}

}  // namespace edge_trace_detail

// One edge's trace as a resumable state. check_edge runs it to its end in one go; the CUDA edge
// kernel (planners/edge_check_lanes.cu) advances it a few steps at a time on lanes that take a new
// edge as soon as theirs ends, so that a warp does not wait for its longest edge. A trace resumed
// where it stopped takes the same samples at the same points as one run straight through (each
// step of sphere_trace depends only on t), so the result is the same bits either way.
struct EdgeTrace {
  Vec3 p0, dir;  // from the canonical first endpoint
  float length_m = 0.0f, t_m = 0.0f;
  float inv_lipschitz = 0.0f;  // the stride per metre of slack along dir
  bool swapped = false, done = false;
  EdgeCheckResult result;  // final once done
};

AB_HD_INLINE EdgeTrace edge_trace_begin(Vec3 a, Vec3 b) {
  using sampling_detail::sqrt_rn;
  EdgeTrace e;
  e.swapped = edge_trace_detail::after(a, b);
  e.p0 = e.swapped ? b : a;
  const Vec3 p1 = e.swapped ? a : b;
  const Vec3 delta = p1 - e.p0;
  e.length_m = sqrt_rn(dot(delta, delta));
  if (!(e.length_m > 0.0f)) return e;  // a point: one sample decides
  e.dir = delta * (1.0f / e.length_m);
  e.inv_lipschitz = inv_l1_lipschitz(e.dir);
  return e;
}

// Up to `steps` more march steps of e (every step is one sample or one bound stride), of a trace
// allowed max_steps in all; clearance_m, max_steps and bound_switch_m as for check_edge, the same
// on every call.
template <class Field>
AB_HD_INLINE void edge_trace_advance(EdgeTrace& e, const Field& field, float clearance_m,
                                     int32_t max_steps, float bound_switch_m, int32_t steps) {
  const edge_trace_detail::SlackField<Field> slack{field, clearance_m};
  EdgeCheckResult& out = e.result;
  if (!(e.length_m > 0.0f)) {  // a point: one sample decides
    out = edge_trace_detail::point_result(slack(e.p0));
    e.done = true;
    return;
  }
  const int32_t left = max_steps - (out.samples + out.bound_samples);
  SphereTraceParams tp;
  tp.inv_lipschitz = e.inv_lipschitz;
  tp.hit_threshold_m = kEdgeMinSlackM;
  tp.probe_m = 0.0f;  // no refinement: the first sample below the threshold is the blocking point
  tp.max_steps = steps < left ? steps : left;
  tp.refine_steps = 0;
  tp.bound_switch_m = bound_switch_m;
  const TraceResult tr = sphere_trace(slack, e.p0, e.dir, e.t_m, e.length_m, tp);
  out.samples += tr.samples;
  out.bound_samples += tr.bound_samples;
  if (tr.status == TraceStatus::kMaxSteps && tp.max_steps < left) {
    e.t_m = tr.t_m;  // the next sample's point: the trace goes on from there
    return;
  }
  // a stop (kStartInside on a resumed trace is a hit at its first sample: blocked there too)
  e.done = true;
  out.free = tr.status == TraceStatus::kMiss;
  if (out.free) {
    out.free_length_m = e.length_m;
  } else {
    const float t = tr.t_m < e.length_m ? tr.t_m : e.length_m;
    out.free_length_m = e.swapped ? e.length_m - t : t;
  }
}

// Checks the segment a-b against `field` (a distance functor, e.g. EsdfEnvField) at clearance_m.
// A bounded field (kernels/trace/cell_bound.h) marches on its bound while the bound's slack is at
// least bound_switch_m (> 0 then).
template <class Field>
AB_HD_INLINE EdgeCheckResult check_edge(const Field& field, Vec3 a, Vec3 b, float clearance_m,
                                        int32_t max_steps, float bound_switch_m = 0.0f) {
  EdgeTrace e = edge_trace_begin(a, b);
  edge_trace_advance(e, field, clearance_m, max_steps, bound_switch_m, max_steps);
  return e.result;
}

}  // namespace aerobatch
