// Informed RRT*'s sampling set: the prolate spheroid's frame and the map from the unit ball into
// it.
//
// Informed set: the prolate spheroid of Gammell et al. (2014) and OMPL, transverse diameter c =
// c_best with the goal point as a focus. With a goal region it leaves out some improving samples
// (a node x can improve on c_best wherever |x - start| + max(0, |x - goal| - tol) < c_best, which
// the spheroid of diameter c_best + tol holds), but it draws 1.6x more densely where paths improve
// most: the superset cost Informed RRT* 0.84 m of mean cost in the window map at 4000 iterations
// against OMPL's planner, and ours with c_best is 0.32 m better than OMPL's there (10,000 seeds,
// bench/RESULTS.md). Once c_best < c_min (only with a goal region) the spheroid is empty, and the
// superset c = c_best + tol is drawn from instead. Foci start and goal, c_min = |goal - start|,
// semi-axes c / 2 and sqrt(c^2 - c_min^2) / 2. A unit-ball draw (uniform_in_unit_ball) is scaled by
// the semi-axes and mapped by the Householder reflection H = I - 2 v v^T / (v^T v) taking the x
// axis onto the start-goal direction (+ - * / sqrt only; a reflection rather than a rotation, which
// gives the same distribution because the scaled ball is symmetric about its axes). The target is
// the spheroid intersected with the sampling box: when the spheroid's volume is at most the box's,
// it is sampled directly and draws outside the box are redrawn; otherwise (a wide spheroid in a
// flat box, as in the forests early on) the box is sampled and draws outside the spheroid redrawn,
// as Gammell et al. do. Both are uniform on the intersection. After kInformedAttempts (32) failed
// draws a plain uniform box sample is taken (never a biased one).
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/core/sampling.h"
#include "kernels/core/vec3.h"

namespace aerobatch {

// draws from the spheroid (or the box) before a plain box sample is taken
constexpr int32_t kInformedAttempts = 32;

// The informed spheroid's frame for foci start and goal: centre, c_min and the Householder vector
// taking the x axis onto the start-goal direction.
struct InformedFrame {
  Vec3 centre;
  Vec3 hv;
  float hv2 = 1.0f;
  float c_min = 0.0f;
};

AB_HD_INLINE InformedFrame informed_frame(Vec3 start, Vec3 goal) {
  InformedFrame f;
  const Vec3 gs = goal - start;
  f.c_min = sampling_detail::sqrt_rn(dot(gs, gs));
  f.centre = (start + goal) * 0.5f;
  const Vec3 axis = f.c_min > 0.0f ? gs * (1.0f / f.c_min) : make_vec3(1.0f, 0.0f, 0.0f);
  // v = e1 + axis (maps e1 to -axis) when axis.x > 0, else e1 - axis (maps e1 to axis)
  f.hv = axis.x > 0.0f ? make_vec3(1.0f + axis.x, axis.y, axis.z)
                       : make_vec3(1.0f - axis.x, -axis.y, -axis.z);
  f.hv2 = dot(f.hv, f.hv);
  return f;
}

// A point u of the unit ball mapped into the spheroid of transverse diameter c (>= c_min): scaled
// by the semi-axes c / 2 and sqrt(c^2 - c_min^2) / 2, reflected by H, moved to the centre.
AB_HD_INLINE Vec3 spheroid_point(const InformedFrame& f, float c, Vec3 u) {
  using sampling_detail::sqrt_rn;
  const float c2 = c * c - f.c_min * f.c_min;
  const float r1 = 0.5f * c, r2 = 0.5f * sqrt_rn(c2 > 0.0f ? c2 : 0.0f);
  const Vec3 sc = make_vec3(u.x * r1, u.y * r2, u.z * r2);
  const float k = 2.0f * dot(f.hv, sc) / f.hv2;
  return f.centre + (sc - f.hv * k);
}

}  // namespace aerobatch
