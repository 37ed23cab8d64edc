// Geometric tracking control on SE(3) (Lee, Leok and McClamroch 2010) with differential-flatness
// feed-forward, in this project's z-up frame:
//   e_x = p - p_d, e_v = v - v_d
//   F_d = -kx e_x - kv e_v + m g e3 + m a_d,  thrust f = clamp(F_d . R e3, 0.2 m g, 0.8 f_max)
//   b3d = F_d / |F_d|, b2d = b3d x x_c / |.|, b1d = b2d x b3d, R_d = [b1d b2d b3d]
//   e_R = 1/2 vee(R_d^T R - R^T R_d), e_W = Omega - R^T R_d Omega_d
//   tau = -kR e_R - kW e_W + Omega x J Omega - J (hat(Omega) R^T R_d Omega_d - R^T R_d alpha_d)
// The gains are per axis; kx, kv are scaled by the mass and kR, kW by the inertia, so one set of
// natural frequencies (per preset) serves a randomised batch. Omega_d and alpha_d come from
// flat_to_state on the reference. The output goes through the desaturating inverse mixer.
#pragma once

#include "kernels/dynamics/flatness.h"
#include "kernels/dynamics/math3.h"
#include "kernels/dynamics/mixer.h"
#include "kernels/dynamics/rigid_body.h"

namespace aerobatch::dyn {

template <class T>
struct Se3Gains {
  T kx[3], kv[3];  // 1/s^2 and 1/s (multiplied by the mass)
  T kR[3], kW[3];  // 1/s^2 and 1/s (multiplied by the inertia)
};

template <class T>
AB_HD_INLINE V3<T> vee_skew_part(const M3<T>& A) {  // vee(1/2 (A - A^T))
  return v3(T(0.5) * (A.m[7] - A.m[5]), T(0.5) * (A.m[2] - A.m[6]), T(0.5) * (A.m[3] - A.m[1]));
}

template <class T>
struct ControlOut {
  Wrench<T> wrench;
  T w_cmd[4];
  V3<T> e_x;
};

template <class T>
AB_HD_INLINE ControlOut<T> se3_control(const QuadParams<T>& P, const Se3Gains<T>& G,
                                       const QuadState<T>& s, const FlatOutput<T>& ref) {
  ControlOut<T> out;
  const FlatState<T> ff = flat_to_state(P, ref);
  const M3<T> R = quat_to_R(s.q);
  const V3<T> ex = s.p - ref.p, ev = s.v - ref.v;
  const T m = P.mass;
  const V3<T> Fd = v3(-G.kx[0] * m * ex.x - G.kv[0] * m * ev.x + m * ref.a.x,
                      -G.kx[1] * m * ex.y - G.kv[1] * m * ev.y + m * ref.a.y,
                      -G.kx[2] * m * ex.z - G.kv[2] * m * ev.z + m * (ref.a.z + P.gravity));
  const V3<T> b3 = R.col(2);
  T f = dot(Fd, b3);
  // keep a floor of collective thrust: with w_min = 0 and no thrust, no torque is available
  // (rotors do not reverse), and a vehicle upside down could not right itself
  const T f_min = T(0.2) * m * P.gravity;
  if (f < f_min) f = f_min;
  // and a ceiling below the rotors' maximum, so that some torque authority is always left
  const T f_max = T(0.8) * T(4) * P.kf * P.w_max * P.w_max;
  if (f > f_max) f = f_max;
  const T nF = norm(Fd);
  const V3<T> b3d = nF > T(1e-9) ? Fd * (T(1) / nF) : v3(T(0), T(0), T(1));
  const V3<T> xc = v3(ref.yaw_c, ref.yaw_s, T(0));
  V3<T> b2d = cross(b3d, xc);
  const T n2 = norm(b2d);
  b2d = n2 > T(1e-9) ? b2d * (T(1) / n2) : v3(T(0), T(1), T(0));
  const V3<T> b1d = cross(b2d, b3d);
  const M3<T> Rd = from_cols(b1d, b2d, b3d);
  const M3<T> RdtR = mul_tn(Rd, R);  // Rd^T R; its transpose is R^T Rd
  const V3<T> eR = vee_skew_part(RdtR);
  const V3<T> Wd_b = mul_t(RdtR, ff.omega);  // R^T Rd Omega_d
  const V3<T> Ad_b = mul_t(RdtR, ff.alpha);
  const V3<T> eW = s.omega - Wd_b;
  const V3<T> J = v3(P.inertia[0], P.inertia[1], P.inertia[2]);
  const V3<T> gyro = cross(s.omega, hadamard(J, s.omega));
  const V3<T> ffw = hadamard(J, cross(s.omega, Wd_b) - Ad_b);
  const V3<T> tau =
      v3(-G.kR[0] * J.x * eR.x - G.kW[0] * J.x * eW.x, -G.kR[1] * J.y * eR.y - G.kW[1] * J.y * eW.y,
         -G.kR[2] * J.z * eR.z - G.kW[2] * J.z * eW.z) +
      gyro - ffw;
  out.wrench = Wrench<T>{f, tau};
  mix_inverse(P, out.wrench, out.w_cmd, true);
  out.e_x = ex;
  return out;
}

}  // namespace aerobatch::dyn
