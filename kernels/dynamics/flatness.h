// Differential flatness of the quadrotor (Mellinger and Kumar 2011), exact for the yaw
// parameterisation x_c = (cos yaw, sin yaw, 0), y_b = z_b x x_c / |z_b x x_c|, x_b = y_b x z_b.
// Yaw enters as its cosine and sine (computed on the host), so no transcendental runs here.
//
//   t = a + g e3, thrust T = m |t|, z_b = t / |t|
//   body rates: q = z_b'.x_b, p = -z_b'.y_b, r = (p z_b.x_c + y_b.x_c') / (x_b.x_c)
//     (from y_b . x_c = 0 differentiated), z_b' = (j - z_b (z_b.j)) / |t|
//   angular acceleration from the snap: z_b'' = (s - z_b (z_b.s) - z_b (z_b'.j) - 2 z_b' (z_b.j)) /
//   |t|,
//     q' = z_b''.x_b - p r, p' = q r - z_b''.y_b, r' from the second derivative of y_b . x_c = 0
//   torque = J Omega' + Omega x J Omega (Euler), rotor speeds through the inverse mixer.
// Drag is not modelled here (the feed-forward assumes drag-free flight). Degenerate when
// x_c is parallel to z_b (never within +-90 deg of tilt).
#pragma once

#include "kernels/dynamics/math3.h"
#include "kernels/dynamics/mixer.h"
#include "kernels/dynamics/params.h"

namespace aerobatch::dyn {

template <class T>
struct FlatOutput {
  V3<T> p, v, a, j, s;  // position and derivatives up to snap, world frame
  T yaw_c, yaw_s;       // cos(yaw), sin(yaw)
  T yaw_rate, yaw_acc;  // rad/s, rad/s^2
};

template <class T>
struct FlatState {
  T thrust;      // N
  M3<T> R;       // R_world_body
  V3<T> omega;   // body rates
  V3<T> alpha;   // body angular acceleration
  V3<T> torque;  // body torque
  T w[4];        // rotor speeds (inverse mixer, no desaturation)
};

template <class T>
AB_HD_INLINE FlatState<T> flat_to_state(const QuadParams<T>& P, const FlatOutput<T>& f) {
  FlatState<T> o;
  const V3<T> t = v3(f.a.x, f.a.y, f.a.z + P.gravity);
  const T nt = norm(t);
  const V3<T> zb = t * (T(1) / nt);
  const V3<T> xc = v3(f.yaw_c, f.yaw_s, T(0));
  const V3<T> xcd = v3(-f.yaw_s, f.yaw_c, T(0)) * f.yaw_rate;
  const V3<T> xcdd = v3(-f.yaw_s, f.yaw_c, T(0)) * f.yaw_acc - xc * (f.yaw_rate * f.yaw_rate);
  V3<T> yb = cross(zb, xc);
  yb = yb * (T(1) / norm(yb));
  const V3<T> xb = cross(yb, zb);
  o.R = from_cols(xb, yb, zb);
  o.thrust = P.mass * nt;
  const T zj = dot(zb, f.j);
  const V3<T> zd = (f.j - zb * zj) * (T(1) / nt);
  const T q = dot(zd, xb);
  const T p = -dot(zd, yb);
  const T xbxc = dot(xb, xc);
  const T zbxc = dot(zb, xc);
  const T r = (p * zbxc + dot(yb, xcd)) / xbxc;
  o.omega = v3(p, q, r);
  const V3<T> zdd = (f.s - zb * dot(zb, f.s) - zb * dot(zd, f.j) - zd * (T(2) * zj)) * (T(1) / nt);
  const T qd = dot(zdd, xb) - p * r;
  const T pd = q * r - dot(zdd, yb);
  // d/dt [r (x_b.x_c)] = d/dt [p (z_b.x_c) + y_b.x_c']
  const V3<T> xbd = yb * r - zb * q;
  const V3<T> ybd = zb * p - xb * r;
  const V3<T> zbd = xb * q - yb * p;
  const T rhs = pd * zbxc + p * (dot(zbd, xc) + dot(zb, xcd)) + dot(ybd, xcd) + dot(yb, xcdd);
  const T rd = (rhs - r * (dot(xbd, xc) + dot(xb, xcd))) / xbxc;
  o.alpha = v3(pd, qd, rd);
  const V3<T> J = v3(P.inertia[0], P.inertia[1], P.inertia[2]);
  o.torque = hadamard(J, o.alpha) + cross(o.omega, hadamard(J, o.omega));
  mix_inverse(P, Wrench<T>{o.thrust, o.torque}, o.w, false);
  return o;
}

}  // namespace aerobatch::dyn
