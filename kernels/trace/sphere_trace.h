// Sphere tracing of one ray through a Lipschitz field, with a final refinement onto its first
// zero crossing. Generic in the field: the depth renderer traces the trilinear ESDF with it, and
// the planner's edge checks can trace a field minus a clearance the same way.
//
// The march. A field with |gradient| <= L is positive on the whole ball of radius phi(p) / L about
// a point p with phi(p) > 0, so stepping t += phi * (1 / L) can never step over the first zero
// crossing of phi along the ray. The trilinear ESDF interpolant has L = sqrt(3)
// (kernels/esdf/trilinear.h); kInvSqrt3 is 1 / sqrt(3) rounded down. Along one ray the bound can
// be tighter: inv_l1_lipschitz(dir) below (the depth renderer's default).
//
// The hit. The march stops at the first sample with phi = d < hit_threshold_m. The crossing is
// then looked for just ahead, by up to three probes at t + 2d, t + 8d and t + probe_m (clamped to
// t_end; skipped where not beyond the previous one). Short probes first: a head-on crossing (slope
// of phi along the ray <= -1/2) is met by the first, an oblique one (slope <= -1/8) by the second,
// and a thin sliver of obstacle is less likely to be stepped over whole than by one long probe.
// The first probe reading <= 0 closes a bracket with the last positive point: refine_steps
// bisections shrink it (keeping phi > 0 at the low end), and one secant step between its ends puts
// the hit on the zero crossing, within the final bracket (at most probe_m / 2^refine_steps). If
// every probe reads > 0 (a grazing ray, or one passing within the threshold of a surface without
// touching it) the hit stays at t, where phi < hit_threshold_m: never past the first crossing.
// The probes are the one step not covered by the Lipschitz argument: a bracket could hold three
// crossings (a sliver thinner than the probe, then another surface, all within probe_m), and
// bisection could then settle on a later one, at most probe_m past the first. No such ray was
// seen over the ~500k rays of tests/test_render*.cpp, which check every ray against a dense march.
//
// Results (TraceStatus):
//   kHit          t_m on (or, for a threshold hit, just before) the first zero crossing;
//   kMiss         the march passed t_end without coming within the threshold of a surface;
//   kStartInside  phi(origin + t_begin dir) <= 0: t_m = t_begin, nothing traced;
//   kMaxSteps     max_steps march samples were taken without a hit or a miss: t_m = where the
//                 march stopped (a lower bound on the first crossing).
// `samples` counts every field evaluation (march, probes and bisection), for cost accounting: at
// most max_steps + 3 + refine_steps.
//
// Bounded fields (kernels/trace/cell_bound.h: a field with march_sample(p, inv_dir, switch_m))
// march on a cheap lower bound of the field while it reads at least bound_switch_m. A bound b
// that holds on a region the ray stays in for reach_m makes the stride reach_m + b / L: positive
// up to the region's exit, and from there on by the Lipschitz argument. Below the switch the step
// is the exact one above, so hits, probes and refinement are unchanged. Those steps count in
// `bound_samples`, not `samples`, and toward max_steps like any other march step. With a field
// that has march_solve (a bounded field that solves), a cell where the bound claims nothing (it
// touches an obstacle) is solved instead: its first crossing is the hit (kernels/trace/
// cell_crossing.h: on the interpolant's zero set, no threshold), or the march goes on past the
// cell; a solve counts as one sample and one step.
//
// Cell-slope fields (kernels/trace/esdf_field.h: a field with slope_sample(p, ray)) report with
// each sample the largest rate at which the field can fall along the ray inside the sample's cell
// (slope) and how far the ray stays in it (exit). The stride is then the longest of d / L and
// d / slope where that ends inside the cell, or exit + (d - slope exit) / L past it: the field is
// positive on all of it by the same argument, with the cell's bound on the cell's part. One sample
// a step as before; the points differ, so do the results (never the guarantee).
//
// The shape of the loop. Whether a bounded field solves is a property of its type
// (EsdfBoundedField's kSolve), so that a kernel carries one loop, with only the kind of step it
// takes; a threshold hit's probes and bisections end the trace and sit after the march's loop.
#pragma once

#include <cmath>
#include <cstdint>
#include <type_traits>
#include <utility>

#include "kernels/core/host_device.h"
#include "kernels/core/vec3.h"
#include "kernels/trace/cell_slope.h"
#include "kernels/trace/sign_bracket.h"

namespace aerobatch {

// 1 / sqrt(3) = 0.5773502691896..., rounded down to float (0.57735025882720947...), so a step is
// never longer than the gradient bound allows.
constexpr float kInvSqrt3 = 0.57735025882720947265625f;

// A per-ray bound for fields whose partial derivatives are each at most 1 in magnitude (the
// trilinear ESDF: each is a convex combination of neighbour differences of at most one voxel):
// |grad . dir| <= |dir_x| + |dir_y| + |dir_z| (Hoelder), which is sqrt(3) only along a cube
// diagonal and 1 along an axis, so strides grow by up to 1.73x with the same guarantee. The
// result is shrunk by 2^-21, more than the rounding of the sum (2 ulp) and of the division
// (1 ulp), so the float stride never exceeds the exact bound.
AB_HD_INLINE float inv_l1_lipschitz(Vec3 dir) {
  const float l1 = fabsf(dir.x) + fabsf(dir.y) + fabsf(dir.z);
  return (1.0f / l1) * 0.99999952316284180f;  // 1 - 2^-21
}

struct SphereTraceParams {
  float inv_lipschitz = kInvSqrt3;  // stride per unit of field value: 1 / (gradient bound)
  float hit_threshold_m = 0.0f;     // the march stops where the field reads less than this
  float probe_m = 0.0f;             // how far past a threshold hit the crossing is looked for
  int32_t max_steps = 256;          // march samples, at most
  int32_t refine_steps = 6;         // bisection steps on a found bracket
  float bound_switch_m = 0.0f;      // bounded fields: march on the bound while it reads >= this
};

enum class TraceStatus : uint8_t { kHit = 0, kMiss = 1, kStartInside = 2, kMaxSteps = 3 };

struct TraceResult {
  float t_m = 0.0f;
  TraceStatus status = TraceStatus::kMiss;
  int32_t samples = 0;
  int32_t bound_samples = 0;  // march steps taken on a bounded field's bound
};

namespace sphere_trace_detail {
template <class Field, class = void>
struct HasMarchSample : std::false_type {};
template <class Field>
struct HasMarchSample<Field, decltype(void(std::declval<const Field&>().march_sample(
                                 Vec3{}, Vec3{}, 0.0f)))> : std::true_type {};
template <class Field, class = void>
struct HasSlopeSample : std::false_type {};
template <class Field>
struct HasSlopeSample<Field, decltype(void(std::declval<const Field&>().slope_sample(
                                 Vec3{}, std::declval<const Field&>().slope_ray(Vec3{}))))>
    : std::true_type {};
template <class Field, class = void>
struct HasMarchSolve : std::false_type {};
template <class Field>
struct HasMarchSolve<Field, decltype(void(std::declval<const Field&>().march_solve(
                                Vec3{}, Vec3{}, Vec3{}, 0.0f, 0.0f, 0.0f)))> : std::true_type {};
}  // namespace sphere_trace_detail

AB_HD_INLINE Vec3 ray_point(Vec3 origin, Vec3 dir, float t) { return origin + dir * t; }

namespace sphere_trace_detail {

// A threshold hit at t (the sample there read d): r with the hit on the crossing the probes and
// bisections find ahead, or at t where they find none.
template <class Field>
AB_HD_INLINE TraceResult refine_hit(const Field& field, Vec3 origin, Vec3 dir, float t, float d,
                                    float t_end, const SphereTraceParams& p, TraceResult r) {
  r.status = TraceStatus::kHit;
  r.t_m = t;
  const auto at = [&](float s) {  // a sample, counted
    const float v = field(ray_point(origin, dir, s));
    ++r.samples;
    return v;
  };
  // probe ahead for a sign change; b.lo is the last point known to read > 0
  SignBracket b{t, d, t, d};
  bool bracket = false;
  for (int32_t k = 0; k < 3 && !bracket; ++k) {
    float ahead = k == 0 ? 2.0f * d : (k == 1 ? 8.0f * d : p.probe_m);
    if (ahead > p.probe_m) ahead = p.probe_m;
    float t_probe = t + ahead;
    if (t_probe > t_end) t_probe = t_end;
    if (!(t_probe > b.lo)) continue;
    bracket = b.take(t_probe, at(t_probe));
  }
  if (!bracket) return r;  // no crossing within the probes: a threshold hit at t
  b.bisect(at, p.refine_steps);
  r.t_m = b.secant();
  return r;
}

// The stride from a sample d (exact, or a bound) and the cell's bound and reach
template <bool kBounded>
AB_HD_INLINE float stride_of(float d, bool exact, float bound, float reach, float inv_lipschitz) {
  float stride = d * inv_lipschitz;
  if constexpr (kBounded) {
    // the cell's bound carries to its exit: the longer of the two sound strides
    const float via_cell = reach + bound * inv_lipschitz;
    stride = exact ? (via_cell > stride ? via_cell : stride) : via_cell;
  }
  return stride;
}

// The stride from a sample d > 0 with its cell's slope bound: the cell's part, then the global
// bound past the cell's exit (never shorter than d * inv_lipschitz alone)
AB_HD_INLINE float slope_stride(float d, float slope, float exit_m, float inv_lipschitz) {
  const float plain = d * inv_lipschitz;
  const float drop = slope * exit_m;  // the most the field can fall before the exit
  const float via = d > drop ? exit_m + (d - drop) * inv_lipschitz : d / slope;
  return via > plain ? via : plain;
}

// The march. Every way out of the loop is one break, and what the trace found is read after it
// from the state it left (the step count, the last sample, whether that was exact), so that the
// loop itself carries no status: a step is a sample, one comparison against the hit level, a
// stride and one against t_end. Each ray takes the same samples at the same points as with a
// status set at each way out (or a return there); what differs is the code the warp runs: on an
// H100 the one-break form took the exact march's W1 batch from 7.97 to 4.09 ms at the same share
// of issue slots busy (80 %), so half the instructions (bench/RESULTS.md, session 23).
// kSolve: the field's march_solve at every step, which ends the trace at a crossing or moves t
// past the cell.
template <bool kSolve, class Field>
AB_HD_INLINE TraceResult trace(const Field& field, Vec3 origin, Vec3 dir, float t_begin,
                               float t_end, const SphereTraceParams& p) {
  constexpr bool kBounded = HasMarchSample<Field>::value;
  constexpr bool kSlope = HasSlopeSample<Field>::value;
  static_assert(!(kBounded && kSlope), "a field is bounded or reports its cell slope, not both");
  TraceResult r;
  float t = t_begin;
  Vec3 inv_dir;
  if constexpr (kBounded) inv_dir = make_vec3(1.0f / dir.x, 1.0f / dir.y, 1.0f / dir.z);
  struct NoSlopeRay {};
  std::conditional_t<kSlope, CellSlopeRay, NoSlopeRay> slope_ray{};
  if constexpr (kSlope) slope_ray = field.slope_ray(dir);
  // d < hit_threshold_m or d <= 0 (or NaN) as one comparison: !(d >= hit_at), where hit_at is the
  // threshold, or the least positive float when the threshold is not positive (ftz off: d > 0
  // is d >= 2^-149)
  const float hit_at = p.hit_threshold_m > 1.40129846e-45f ? p.hit_threshold_m : 1.40129846e-45f;
  float d = 0.0f;       // the last sample
  bool exact = true;    // the last step sampled the field (not a bound)
  bool solved = false;  // kSolve: a solve ended the trace, r.status and t set
  int32_t step = 0;
  for (; step < p.max_steps; ++step) {
    float bound = 0.0f, reach = 0.0f;
    if constexpr (kBounded) {
      const Vec3 at = ray_point(origin, dir, t);
      MarchSample s;
      if constexpr (kSolve) {
        s = field.march_solve(at, dir, inv_dir, t, t_end, p.bound_switch_m);
        if (s.solved) {  // one sample and one step
          ++r.samples;
          if (s.crossing) {
            r.status = step == 0 && s.t_m == t ? TraceStatus::kStartInside : TraceStatus::kHit;
            t = s.t_m < t_end ? s.t_m : t_end;
            solved = true;
            break;
          }
          if (s.t_m > t_end) {
            t = t_end;
            r.status = TraceStatus::kMiss;
            solved = true;
            break;
          }
          t = s.t_m;
          continue;
        }
      } else {
        s = field.march_sample(at, inv_dir, p.bound_switch_m);
      }
      d = s.value_m;
      exact = s.exact;
      bound = s.bound_m;
      reach = s.reach_m;
      if (exact)
        ++r.samples;
      else
        ++r.bound_samples;  // d >= bound_switch_m > 0: a stride, never a hit
    } else if constexpr (kSlope) {
      const CellSlope s = field.slope_sample(ray_point(origin, dir, t), slope_ray);
      d = s.value_m;
      bound = s.slope;  // the cell's slope and exit, in the bounded field's slots
      reach = s.exit_m;
    } else {
      d = field(ray_point(origin, dir, t));
    }
    if (exact && !(d >= hit_at)) break;
    float t_next;
    if constexpr (kSlope)
      t_next = t + slope_stride(d, bound, reach, p.inv_lipschitz);
    else
      t_next = t + stride_of<kBounded>(d, exact, bound, reach, p.inv_lipschitz);
    if (t_next > t_end) break;
    t = t_next;
  }
  // the plain march samples once a step: steps taken, the last one included when it broke
  if constexpr (!kBounded) r.samples = step < p.max_steps ? step + 1 : step;
  r.t_m = t;
  if (solved) return r;
  if (step >= p.max_steps) {
    r.status = TraceStatus::kMaxSteps;
    return r;
  }
  if (exact && !(d >= hit_at)) {
    if (d > 0.0f) return refine_hit(field, origin, dir, t, d, t_end, p, r);
    // at the start: inside (or on) a surface; later only when a stride lands exactly on the
    // crossing (rounding), which is the crossing itself
    r.status = step == 0 ? TraceStatus::kStartInside : TraceStatus::kHit;
    return r;
  }
  r.t_m = t_end;  // the stride passed t_end without coming within the threshold of a surface
  r.status = TraceStatus::kMiss;
  return r;
}

}  // namespace sphere_trace_detail

// Traces origin + t * dir for t in [t_begin, t_end]; dir should be unit length (the stride
// assumes the field's Lipschitz bound per metre of t). Field: `float operator()(Vec3) const`, and
// optionally `MarchSample march_sample(Vec3 p, Vec3 inv_dir, float switch_m) const` (then
// bound_switch_m > 0), or that and `MarchSample march_solve(p, dir, inv_dir, t, t_end, switch_m)
// const` (then every step is a march_solve).
template <class Field>
AB_HD_INLINE TraceResult sphere_trace(const Field& field, Vec3 origin, Vec3 dir, float t_begin,
                                      float t_end, const SphereTraceParams& p) {
  constexpr bool kSolve = sphere_trace_detail::HasMarchSolve<Field>::value;
  return sphere_trace_detail::trace<kSolve>(field, origin, dir, t_begin, t_end, p);
}

}  // namespace aerobatch
