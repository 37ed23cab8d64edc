// Quadrotor rigid-body dynamics with first-order motor lag and linear body drag, and its
// integrators (classic RK4 and forward Euler). The rotor command is held over a step.
//
//   p' = v
//   v' = (R (0, 0, kf sum w_i^2) - R D R^T v) / m - g e3           (D = diag(drag))
//   q' = 1/2 q (x) (0, Omega)                                      (Omega in body frame)
//   Omega' = J^-1 (tau(w) - Omega x J Omega)
//   w' = (w_cmd - w) / tau_motor            (tau_motor <= 0: w = w_cmd, no lag state)
//
// RK4 on the motor lag alone is stable for dt < 2.785 tau_motor (the real-axis bound of RK4's
// stability region), forward Euler for dt < 2 tau_motor. The quaternion is renormalised after
// every step.
#pragma once

#include "kernels/dynamics/math3.h"
#include "kernels/dynamics/mixer.h"
#include "kernels/dynamics/params.h"

namespace aerobatch::dyn {

enum class Integrator : int { kRk4 = 0, kEuler = 1 };

template <class T>
struct QuadState {
  V3<T> p, v;
  Quat<T> q;
  V3<T> omega;  // body rates, rad/s
  T w[4];       // rotor speeds, rad/s
};

template <class T>
AB_HD_INLINE QuadState<T> state_derivative(const QuadParams<T>& P, const QuadState<T>& s,
                                           const T w_cmd[4]) {
  QuadState<T> d;
  T w[4];
  const bool lag = P.tau_motor > T(0);
  for (int i = 0; i < 4; ++i) {
    w[i] = lag ? s.w[i] : w_cmd[i];
    d.w[i] = lag ? (w_cmd[i] - s.w[i]) / P.tau_motor : T(0);
  }
  const Wrench<T> wr = mix_forward(P, w);
  const M3<T> R = quat_to_R(s.q);
  const V3<T> vb = mul_t(R, s.v);
  const V3<T> drag_b = v3(-P.drag[0] * vb.x, -P.drag[1] * vb.y, -P.drag[2] * vb.z);
  const V3<T> f_b = v3(drag_b.x, drag_b.y, drag_b.z + wr.thrust);
  const V3<T> f_w = mul(R, f_b);
  const T inv_m = T(1) / P.mass;
  d.p = s.v;
  d.v = v3(f_w.x * inv_m, f_w.y * inv_m, f_w.z * inv_m - P.gravity);
  const Quat<T> om{T(0), s.omega.x, s.omega.y, s.omega.z};
  const Quat<T> qd = qmul(s.q, om);
  d.q = {T(0.5) * qd.w, T(0.5) * qd.x, T(0.5) * qd.y, T(0.5) * qd.z};
  const V3<T> J = v3(P.inertia[0], P.inertia[1], P.inertia[2]);
  const V3<T> gyro = cross(s.omega, hadamard(J, s.omega));
  const V3<T> t = wr.torque - gyro;
  d.omega = v3(t.x / J.x, t.y / J.y, t.z / J.z);
  return d;
}

// s + h * d
template <class T>
AB_HD_INLINE QuadState<T> axpy(const QuadState<T>& s, T h, const QuadState<T>& d) {
  QuadState<T> r;
  r.p = s.p + d.p * h;
  r.v = s.v + d.v * h;
  r.q = {s.q.w + h * d.q.w, s.q.x + h * d.q.x, s.q.y + h * d.q.y, s.q.z + h * d.q.z};
  r.omega = s.omega + d.omega * h;
  for (int i = 0; i < 4; ++i) r.w[i] = s.w[i] + h * d.w[i];
  return r;
}

template <class T>
AB_HD_INLINE QuadState<T> integrate_step(const QuadParams<T>& P, const QuadState<T>& s,
                                         const T w_cmd[4], T dt, Integrator integ) {
  QuadState<T> out;
  if (integ == Integrator::kEuler) {
    out = axpy(s, dt, state_derivative(P, s, w_cmd));
  } else {
    const T h2 = dt * T(0.5);
    const QuadState<T> k1 = state_derivative(P, s, w_cmd);
    const QuadState<T> k2 = state_derivative(P, axpy(s, h2, k1), w_cmd);
    const QuadState<T> k3 = state_derivative(P, axpy(s, h2, k2), w_cmd);
    const QuadState<T> k4 = state_derivative(P, axpy(s, dt, k3), w_cmd);
    const T h6 = dt / T(6);
    // sum (k1 + 2 k2 + 2 k3 + k4) component by component, in a fixed order
    QuadState<T> sum = axpy(axpy(axpy(k1, T(2), k2), T(2), k3), T(1), k4);
    out = axpy(s, h6, sum);
  }
  out.q = qnormalize(out.q);
  if (!(P.tau_motor > T(0)))
    for (int i = 0; i < 4; ++i) out.w[i] = w_cmd[i];
  return out;
}

}  // namespace aerobatch::dyn
