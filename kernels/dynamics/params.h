// Quadrotor parameters as the kernels see them (one struct per env), and the X rotor layout.
//
// Rotor layout (X configuration, body x forward, y left, z up), rotors i = 0..3 at
//   0: (+d, +d)  front left     1: (+d, -d)  front right
//   2: (-d, -d)  rear right     3: (-d, +d)  rear left,      d = arm / sqrt(2),
// spin sign s = (+1, -1, +1, -1): rotor i adds yaw torque s_i * km * w_i^2 about body +z
// (the reaction torque of its drag; diagonal rotors share a sign). Thrust kf * w_i^2 along +z.
#pragma once

#include "kernels/core/host_device.h"

namespace aerobatch::dyn {

template <class T>
struct QuadParams {
  T mass;          // kg
  T inertia[3];    // Ixx, Iyy, Izz, kg m^2 (diagonal)
  T arm;           // m, centre to rotor axis
  T kf;            // N / (rad/s)^2
  T km;            // N m / (rad/s)^2
  T w_min, w_max;  // rad/s
  T tau_motor;     // s; <= 0: no lag (rotor speed = command)
  T drag[3];       // linear body drag, N / (m/s), per body axis
  T gravity;       // m/s^2
};

AB_HD_INLINE int rotor_spin(int i) { return (i & 1) ? -1 : 1; }
// Sign of rotor i's x and y offset (multiply by d = arm / sqrt 2).
AB_HD_INLINE int rotor_sx(int i) { return i < 2 ? 1 : -1; }
AB_HD_INLINE int rotor_sy(int i) { return (i == 0 || i == 3) ? 1 : -1; }

template <class T, class U>
AB_HD_INLINE QuadParams<T> cast_params(const QuadParams<U>& p) {
  QuadParams<T> r;
  r.mass = T(p.mass);
  for (int k = 0; k < 3; ++k) r.inertia[k] = T(p.inertia[k]);
  r.arm = T(p.arm);
  r.kf = T(p.kf);
  r.km = T(p.km);
  r.w_min = T(p.w_min);
  r.w_max = T(p.w_max);
  r.tau_motor = T(p.tau_motor);
  for (int k = 0; k < 3; ++k) r.drag[k] = T(p.drag[k]);
  r.gravity = T(p.gravity);
  return r;
}

}  // namespace aerobatch::dyn
