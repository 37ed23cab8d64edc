// Rigid transforms for cameras and bodies: Hamilton quaternions (w, x, y, z) and translations.
//
// T_a_b maps coordinates in frame b to frame a: p_a = R(q_a_b) p_b + t_a_b. Everything is built
// from + - * / only (no library transcendental, no FMA: the build forbids contraction), so the
// CPU and the GPU rotate every ray bit for bit alike.
#pragma once

#include "kernels/core/host_device.h"
#include "kernels/core/vec3.h"

namespace aerobatch {

struct Quat {
  float w = 1.0f, x = 0.0f, y = 0.0f, z = 0.0f;
};

struct RigidTransform {
  Vec3 translation_m;  // origin of frame b, in frame a
  Quat rotation;       // b to a; need not be exactly unit (rotation_matrix divides by |q|^2)
};

struct Mat3 {
  Vec3 row0, row1, row2;
};

// Hamilton product a * b: rotating by b first, then by a.
AB_HD_INLINE Quat quat_multiply(Quat a, Quat b) {
  Quat q;
  q.w = a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z;
  q.x = a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y;
  q.y = a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x;
  q.z = a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w;
  return q;
}

// The rotation matrix of q / |q|. Dividing by |q|^2 (s = 2 / |q|^2) instead of assuming a unit
// quaternion keeps the matrix orthonormal for an input normalised only to a few digits (poses
// read from files), without a square root. q must be nonzero.
AB_HD_INLINE Mat3 rotation_matrix(Quat q) {
  const float n2 = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
  const float s = 2.0f / n2;
  const float xx = q.x * q.x * s, yy = q.y * q.y * s, zz = q.z * q.z * s;
  const float xy = q.x * q.y * s, xz = q.x * q.z * s, yz = q.y * q.z * s;
  const float wx = q.w * q.x * s, wy = q.w * q.y * s, wz = q.w * q.z * s;
  Mat3 r;
  r.row0 = make_vec3(1.0f - (yy + zz), xy - wz, xz + wy);
  r.row1 = make_vec3(xy + wz, 1.0f - (xx + zz), yz - wx);
  r.row2 = make_vec3(xz - wy, yz + wx, 1.0f - (xx + yy));
  return r;
}

AB_HD_INLINE Vec3 mat_mul(const Mat3& r, Vec3 v) {
  return make_vec3(dot(r.row0, v), dot(r.row1, v), dot(r.row2, v));
}

// T_a_c = T_a_b * T_b_c.
AB_HD_INLINE RigidTransform compose(const RigidTransform& T_a_b, const RigidTransform& T_b_c) {
  RigidTransform T_a_c;
  T_a_c.translation_m =
      T_a_b.translation_m + mat_mul(rotation_matrix(T_a_b.rotation), T_b_c.translation_m);
  T_a_c.rotation = quat_multiply(T_a_b.rotation, T_b_c.rotation);
  return T_a_c;
}

}  // namespace aerobatch
