// Rotor mixer: wrench (collective thrust F along body +z, body torques tx, ty, tz) <-> rotor
// speeds, for the X layout of params.h. With u_i = w_i^2:
//   F = kf sum u_i,  tx = kf d sum sy_i u_i,  ty = -kf d sum sx_i u_i,  tz = km sum s_i u_i.
// The inverse is closed form (the columns are orthogonal):
//   u_i = F / (4 kf) + sy_i tx / (4 kf d) - sx_i ty / (4 kf d) + s_i tz / (4 km).
// The roll/pitch and yaw parts each sum to zero over the rotors, so the mean of u carries the
// collective alone; that is what makes the desaturation below keep the thrust.
#pragma once

#include "kernels/dynamics/math3.h"
#include "kernels/dynamics/params.h"

namespace aerobatch::dyn {

template <class T>
struct Wrench {
  T thrust;      // N along body +z
  V3<T> torque;  // N m, body frame
};

template <class T>
AB_HD_INLINE T half_diag(const QuadParams<T>& p) {
  return p.arm * T(0.70710678118654752440);
}

// Forward mixer: the wrench rotor speeds w (rad/s) produce.
template <class T>
AB_HD_INLINE Wrench<T> mix_forward(const QuadParams<T>& p, const T w[4]) {
  const T d = half_diag(p);
  T f = T(0), tx = T(0), ty = T(0), tz = T(0);
  for (int i = 0; i < 4; ++i) {
    const T u = w[i] * w[i];
    f = f + u;
    tx = tx + T(rotor_sy(i)) * u;
    ty = ty - T(rotor_sx(i)) * u;
    tz = tz + T(rotor_spin(i)) * u;
  }
  return {p.kf * f, v3(p.kf * d * tx, p.kf * d * ty, p.km * tz)};
}

// The largest a in [0, 1] with lo <= base_i + a delta_i <= hi for all i (base within limits).
template <class T>
AB_HD_INLINE T feasible_scale(const T base[4], const T delta[4], T lo, T hi) {
  T a = T(1);
  for (int i = 0; i < 4; ++i) {
    T lim = T(1);
    if (delta[i] > T(0)) lim = (hi - base[i]) / delta[i];
    if (delta[i] < T(0)) lim = (lo - base[i]) / delta[i];
    if (lim < a) a = lim;
  }
  return a < T(0) ? T(0) : a;
}

struct MixInfo {
  float rp_scale;   // fraction of the roll/pitch torque delivered
  float yaw_scale;  // fraction of the yaw torque delivered
  bool thrust_clamped;
};

// Inverse mixer with thrust-priority desaturation and rotor speed limits. Priorities:
//  1. the collective u_F = F / (4 kf) is clamped into [w_min^2, w_max^2] (thrust kept when
//  possible);
//  2. if the whole demand fits, it is delivered as is; else, if roll/pitch alone fits on the
//     collective, yaw is scaled by the largest b in [0, 1] that still fits (yaw yields first);
//  3. else roll/pitch is scaled by the largest a in [0, 1] that fits, and yaw by the largest b
//     that fits on top of that (usually 0).
// Writes w (rad/s), within [w_min, w_max].
template <class T>
AB_HD_INLINE MixInfo mix_inverse(const QuadParams<T>& p, const Wrench<T>& wr, T w[4],
                                 bool desaturate = true) {
  const T d = half_diag(p);
  const T lo = p.w_min * p.w_min, hi = p.w_max * p.w_max;
  T uf = wr.thrust / (T(4) * p.kf);
  MixInfo info{1.0f, 1.0f, false};
  T base[4], rp[4], yaw[4];
  const T cx = wr.torque.x / (T(4) * p.kf * d), cy = wr.torque.y / (T(4) * p.kf * d);
  const T cz = wr.torque.z / (T(4) * p.km);
  for (int i = 0; i < 4; ++i) {
    rp[i] = T(rotor_sy(i)) * cx - T(rotor_sx(i)) * cy;
    yaw[i] = T(rotor_spin(i)) * cz;
  }
  if (!desaturate) {
    for (int i = 0; i < 4; ++i) {
      T u = uf + rp[i] + yaw[i];
      u = u < lo ? lo : (u > hi ? hi : u);
      w[i] = dsqrt(u);
    }
    return info;
  }
  if (uf < lo) {
    uf = lo;
    info.thrust_clamped = true;
  }
  if (uf > hi) {
    uf = hi;
    info.thrust_clamped = true;
  }
  T full[4], with_rp[4];
  bool full_fits = true, rp_fits = true;
  for (int i = 0; i < 4; ++i) {
    base[i] = uf;
    with_rp[i] = uf + rp[i];
    full[i] = with_rp[i] + yaw[i];
    full_fits = full_fits && full[i] >= lo && full[i] <= hi;
    rp_fits = rp_fits && with_rp[i] >= lo && with_rp[i] <= hi;
  }
  T a = T(1), b = T(1);
  if (!full_fits) {
    if (!rp_fits) a = feasible_scale(base, rp, lo, hi);
    for (int i = 0; i < 4; ++i) base[i] = uf + a * rp[i];
    b = feasible_scale(base, yaw, lo, hi);
  } else {
    for (int i = 0; i < 4; ++i) base[i] = with_rp[i];
  }
  info.rp_scale = float(a);
  info.yaw_scale = float(b);
  for (int i = 0; i < 4; ++i) {
    T u = base[i] + b * yaw[i];
    u = u < lo ? lo : (u > hi ? hi : u);  // rounding only
    w[i] = dsqrt(u);
  }
  return info;
}

}  // namespace aerobatch::dyn
