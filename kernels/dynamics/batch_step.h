// The batched step: per env, `control_steps` (K) closed-loop control steps in one launch, each:
// SE(3) control + mixer (control rate), then `substeps` integrator steps of the rigid body with
// motor lag, with the rotor command held. The state stays in registers between control steps, so
// a launch moves one env's state, parameters and error accumulators once for K control steps.
// State is structure of arrays, env index fastest: component c of env i is state[c * n + i],
// components in kStateDim order (p xyz, v xyz, q wxyz, omega xyz, w 0..3).
#pragma once

#include <cstdint>

#include "kernels/dynamics/rigid_body.h"
#include "kernels/dynamics/se3_control.h"
#include "kernels/dynamics/trajectory_batch.h"

namespace aerobatch::dyn {

constexpr int kStateDim = 17;

template <class T>
AB_HD_INLINE QuadState<T> load_state(const T* s, int64_t n, int64_t i) {
  QuadState<T> q;
  q.p = v3(s[0 * n + i], s[1 * n + i], s[2 * n + i]);
  q.v = v3(s[3 * n + i], s[4 * n + i], s[5 * n + i]);
  q.q = {s[6 * n + i], s[7 * n + i], s[8 * n + i], s[9 * n + i]};
  q.omega = v3(s[10 * n + i], s[11 * n + i], s[12 * n + i]);
  for (int k = 0; k < 4; ++k) q.w[k] = s[(13 + k) * n + i];
  return q;
}

template <class T>
AB_HD_INLINE void store_state(T* s, int64_t n, int64_t i, const QuadState<T>& q) {
  s[0 * n + i] = q.p.x;
  s[1 * n + i] = q.p.y;
  s[2 * n + i] = q.p.z;
  s[3 * n + i] = q.v.x;
  s[4 * n + i] = q.v.y;
  s[5 * n + i] = q.v.z;
  s[6 * n + i] = q.q.w;
  s[7 * n + i] = q.q.x;
  s[8 * n + i] = q.q.y;
  s[9 * n + i] = q.q.z;
  s[10 * n + i] = q.omega.x;
  s[11 * n + i] = q.omega.y;
  s[12 * n + i] = q.omega.z;
  for (int k = 0; k < 4; ++k) s[(13 + k) * n + i] = q.w[k];
}

// Reference time of control step k of a launch that starts at t_ref: the one place this formula
// is written (host code that needs the time of a control step calls it too). k = 0 is t_ref
// itself, so a launch of one control step sees exactly the time it was given, as before K
// existed (even for t_ref = -0 or a non-finite period).
AB_HD_INLINE float control_step_time(float t_ref, int k, float control_period) {
  return k == 0 ? t_ref : t_ref + float(k) * control_period;
}

// One launch body. `w_cmd_open` (4 x n SoA) replaces the controller when non-null. The
// reference of control step k is ref_seq[k] for every env where `ref_seq` is set (K flat outputs
// in this backend's memory), else env i's own trajectory at control_step_time(t_ref, k,
// control_period) where `traj` is set, else `ref` for every env; K > 1 is meant only for
// `ref_seq` and `traj` (QuadBatch sets it only in rollout_controlled and rollout_tracking: a fixed
// reference or command held for K control steps is not a closed loop). err_max / err_sq accumulate
// the position error to the reference at the start of each control step (per env, in registers
// across the K steps; plain per-env writes, no reductions).
struct QuadBatchStep {
  float* state;
  const QuadParams<float>* params;
  const float* w_cmd_open;
  float* err_max;
  float* err_sq;
  int64_t n;
  FlatOutput<float> ref;
  Se3Gains<float> gains;
  float dt;
  int substeps;
  Integrator integ;
  TrajectoryBatchView traj{};
  const FlatOutput<float>* ref_seq = nullptr;
  float t_ref = 0.0f;
  int control_steps = 1;        // K
  float control_period = 0.0f;  // seconds between control steps (dt * substeps)

  AB_HD void operator()(int64_t i) const {
    const QuadParams<float> P = params[i];
    QuadState<float> s = load_state(state, n, i);
    float e_max = 0.0f, e_sq = 0.0f;
    if (err_max) {
      e_max = err_max[i];
      e_sq = err_sq[i];
    }
    bool grew = false;  // err_max is written only where it grew, as one step always did
    for (int step = 0; step < control_steps; ++step) {
      const FlatOutput<float> r =
          ref_seq
              ? ref_seq[step]
              : (traj.empty() ? ref : traj.flat(i, control_step_time(t_ref, step, control_period)));
      float w_cmd[4];
      if (w_cmd_open) {
        for (int k = 0; k < 4; ++k) w_cmd[k] = w_cmd_open[k * n + i];
      } else {
        const ControlOut<float> c = se3_control(P, gains, s, r);
        for (int k = 0; k < 4; ++k) w_cmd[k] = c.w_cmd[k];
      }
      if (err_max) {
        const V3<float> e = s.p - r.p;
        const float e2 = dot(e, e);
        const float en = dsqrt(e2);
        if (en > e_max) {
          e_max = en;
          grew = true;
        }
        e_sq = e_sq + e2;
      }
      for (int k = 0; k < substeps; ++k) s = integrate_step(P, s, w_cmd, dt, integ);
    }
    if (err_max) {
      if (grew) err_max[i] = e_max;
      err_sq[i] = e_sq;
    }
    store_state(state, n, i, s);
  }
};

}  // namespace aerobatch::dyn
