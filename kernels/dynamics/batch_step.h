// The batched step: per env, SE(3) control + mixer once per launch (control rate), then
// `substeps` integrator steps of the rigid body with motor lag, with the rotor command held.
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

// One launch body. `w_cmd_open` (4 x n SoA) replaces the controller when non-null. The
// reference is `ref` for every env, or env i's own trajectory at time t_ref where `traj` is set.
// err_max / err_sq accumulate the position error to the reference at the START of the launch
// (per env; plain per-env writes, no reductions).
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
  float t_ref = 0.0f;

  AB_HD void operator()(int64_t i) const {
    const QuadParams<float> P = params[i];
    QuadState<float> s = load_state(state, n, i);
    const FlatOutput<float> r = traj.empty() ? ref : traj.flat(i, t_ref);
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
      if (en > err_max[i]) err_max[i] = en;
      err_sq[i] = err_sq[i] + e2;
    }
    for (int k = 0; k < substeps; ++k) s = integrate_step(P, s, w_cmd, dt, integ);
    store_state(state, n, i, s);
  }
};

}  // namespace aerobatch::dyn
