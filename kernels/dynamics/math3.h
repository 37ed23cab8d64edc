// Small templated 3-vector, 3x3 matrix and quaternion math for the quadrotor kernels. Scalar type
// T is float in the batched kernels and double in the order-of-accuracy tests. Only + - * / and
// sqrt: the same bits on the CPU and the GPU (ARCHITECTURE.md, "Reproducibility contract").
// Quaternions are Hamilton (w, x, y, z), body to world: v_world = q * v_body * conj(q).
#pragma once

#include <cmath>

#include "kernels/core/host_device.h"

namespace aerobatch::dyn {

// IEEE-rounded square roots on both sides (nvcc -prec-sqrt=true).
AB_HD_INLINE float dsqrt(float a) { return sqrtf(a); }
AB_HD_INLINE double dsqrt(double a) { return sqrt(a); }

template <class T>
struct V3 {
  T x, y, z;
};
template <class T>
AB_HD_INLINE V3<T> v3(T x, T y, T z) {
  return V3<T>{x, y, z};
}
template <class T>
AB_HD_INLINE V3<T> operator+(V3<T> a, V3<T> b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class T>
AB_HD_INLINE V3<T> operator-(V3<T> a, V3<T> b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class T>
AB_HD_INLINE V3<T> operator-(V3<T> a) {
  return {-a.x, -a.y, -a.z};
}
template <class T>
AB_HD_INLINE V3<T> operator*(V3<T> a, T s) {
  return {a.x * s, a.y * s, a.z * s};
}
template <class T>
AB_HD_INLINE V3<T> operator*(T s, V3<T> a) {
  return {a.x * s, a.y * s, a.z * s};
}
template <class T>
AB_HD_INLINE V3<T> hadamard(V3<T> a, V3<T> b) {
  return {a.x * b.x, a.y * b.y, a.z * b.z};
}
template <class T>
AB_HD_INLINE T dot(V3<T> a, V3<T> b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class T>
AB_HD_INLINE V3<T> cross(V3<T> a, V3<T> b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class T>
AB_HD_INLINE T norm(V3<T> a) {
  return dsqrt(dot(a, a));
}

// Row-major 3x3; columns of R_world_body are the body axes in world coordinates.
template <class T>
struct M3 {
  T m[9];
  AB_HD_INLINE V3<T> col(int c) const { return {m[c], m[3 + c], m[6 + c]}; }
};
template <class T>
AB_HD_INLINE M3<T> from_cols(V3<T> a, V3<T> b, V3<T> c) {
  return M3<T>{{a.x, b.x, c.x, a.y, b.y, c.y, a.z, b.z, c.z}};
}
template <class T>
AB_HD_INLINE V3<T> mul(const M3<T>& a, V3<T> v) {
  return {a.m[0] * v.x + a.m[1] * v.y + a.m[2] * v.z, a.m[3] * v.x + a.m[4] * v.y + a.m[5] * v.z,
          a.m[6] * v.x + a.m[7] * v.y + a.m[8] * v.z};
}
template <class T>
AB_HD_INLINE V3<T> mul_t(const M3<T>& a, V3<T> v) {  // a^T v
  return {a.m[0] * v.x + a.m[3] * v.y + a.m[6] * v.z, a.m[1] * v.x + a.m[4] * v.y + a.m[7] * v.z,
          a.m[2] * v.x + a.m[5] * v.y + a.m[8] * v.z};
}
template <class T>
AB_HD_INLINE M3<T> mul_tn(const M3<T>& a, const M3<T>& b) {  // a^T b
  M3<T> r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      r.m[3 * i + j] = a.m[i] * b.m[j] + a.m[3 + i] * b.m[3 + j] + a.m[6 + i] * b.m[6 + j];
  return r;
}

template <class T>
struct Quat {
  T w, x, y, z;
};
template <class T>
AB_HD_INLINE Quat<T> qmul(Quat<T> a, Quat<T> b) {
  return {
      a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
      a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
template <class T>
AB_HD_INLINE Quat<T> qnormalize(Quat<T> q) {
  const T n = dsqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  const T inv = T(1) / n;
  return {q.w * inv, q.x * inv, q.y * inv, q.z * inv};
}
// R_world_body of a unit quaternion.
template <class T>
AB_HD_INLINE M3<T> quat_to_R(Quat<T> q) {
  const T two = T(2);
  const T xx = q.x * q.x, yy = q.y * q.y, zz = q.z * q.z;
  const T xy = q.x * q.y, xz = q.x * q.z, yz = q.y * q.z;
  const T wx = q.w * q.x, wy = q.w * q.y, wz = q.w * q.z;
  return M3<T>{{T(1) - two * (yy + zz), two * (xy - wz), two * (xz + wy), two * (xy + wz),
                T(1) - two * (xx + zz), two * (yz - wx), two * (xz - wy), two * (yz + wx),
                T(1) - two * (xx + yy)}};
}
// Unit quaternion of a rotation matrix (Shepperd's method: the largest pivot), sqrt only.
template <class T>
AB_HD_INLINE Quat<T> R_to_quat(const M3<T>& R) {
  const T* m = R.m;
  const T tr = m[0] + m[4] + m[8];
  Quat<T> q;
  if (tr > m[0] && tr > m[4] && tr > m[8]) {
    const T s = dsqrt(T(1) + tr) * T(2);
    q = {T(0.25) * s, (m[7] - m[5]) / s, (m[2] - m[6]) / s, (m[3] - m[1]) / s};
  } else if (m[0] > m[4] && m[0] > m[8]) {
    const T s = dsqrt(T(1) + m[0] - m[4] - m[8]) * T(2);
    q = {(m[7] - m[5]) / s, T(0.25) * s, (m[1] + m[3]) / s, (m[2] + m[6]) / s};
  } else if (m[4] > m[8]) {
    const T s = dsqrt(T(1) + m[4] - m[0] - m[8]) * T(2);
    q = {(m[2] - m[6]) / s, (m[1] + m[3]) / s, T(0.25) * s, (m[5] + m[7]) / s};
  } else {
    const T s = dsqrt(T(1) + m[8] - m[0] - m[4]) * T(2);
    q = {(m[3] - m[1]) / s, (m[2] + m[6]) / s, (m[5] + m[7]) / s, T(0.25) * s};
  }
  return qnormalize(q);
}

}  // namespace aerobatch::dyn
