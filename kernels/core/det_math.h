// Deterministic elementary functions built from + - * / and sqrt only, so the CPU and the GPU give
// the same bits (library log and cbrt differ between glibc and CUDA; ARCHITECTURE.md
// "Reproducibility contract"). Double precision inside; accuracy against std::log / std::cbrt is
// tested in tests/test_plan_math.cpp (relative error < 1e-12 in double over the tested range).
//
// det_log(x), x > 0 finite normal: x = m * 2^e with m in [sqrt(1/2), sqrt(2)) taken from the bits,
//   log x = e ln 2 + 2 atanh(s), s = (m - 1) / (m + 1), |s| <= 0.1716, by the odd series
//   s + s^3/3 + ... + s^25/25 (13 terms: the first dropped term is below 1e-20 relative).
//   x <= 0, NaN or subnormal: returns -1e300 (the callers only take logs of counts >= 1).
// det_cbrt(x): sign kept; |x| = m * 2^(3q + r) reduced to m * 2^r in [1, 8), seeded by a linear
//   guess on [1, 8) and refined by 7 fixed Newton steps y <- (2y + a / y^2) / 3 (error < 0.3 at
//   the seed, quadratic convergence), then scaled by 2^q exactly (|x| < 1e-300 is first scaled
//   by 2^300). 0 -> 0, NaN -> NaN.
// det_sincos(x), |x| <= 1e6: k = nearest integer to x * 2 / pi, r = x - k pi / 2 with pi / 2 in
//   two parts (Cody and Waite; the first has 33 significant bits, so k * it is exact for
//   |k| < 2^20), |r| <= pi / 4 + tiny; sin r and cos r by their Taylor series to r^19 and r^18
//   (first dropped term < 1e-17 relative), then the quadrant of k. Outside the range: (0, 1)
//   for NaN or |x| > 1e6 (yaw angles are a few turns at most).
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"

namespace aerobatch {

namespace det_math_detail {

AB_HD_INLINE uint64_t double_to_bits(double d) {
#if defined(__CUDA_ARCH__)
  return static_cast<uint64_t>(__double_as_longlong(d));
#else
  uint64_t bits;
  __builtin_memcpy(&bits, &d, sizeof(bits));
  return bits;
#endif
}

AB_HD_INLINE double bits_to_double(uint64_t bits) {
#if defined(__CUDA_ARCH__)
  return __longlong_as_double(static_cast<long long>(bits));
#else
  double d;
  __builtin_memcpy(&d, &bits, sizeof(d));
  return d;
#endif
}

// 2^k for k in the normal exponent range, exactly.
AB_HD_INLINE double pow2i(int32_t k) {
  return bits_to_double(static_cast<uint64_t>(int64_t(k) + 1023) << 52);
}

}  // namespace det_math_detail

constexpr double kDetLn2 = 0.69314718055994530941723212145818;
constexpr double kDetPi = 3.14159265358979323846264338327950;

AB_HD_INLINE double det_log(double x) {
  using namespace det_math_detail;
  if (!(x > 0.0) || !(x < 1.7976931348623157e308)) return -1e300;
  const uint64_t bits = double_to_bits(x);
  int32_t e = int32_t((bits >> 52) & 0x7FFu);
  if (e == 0) return -1e300;  // subnormal: not needed
  e -= 1023;
  double m = bits_to_double((bits & 0x000FFFFFFFFFFFFFull) | (uint64_t(1023) << 52));  // [1, 2)
  if (m > 1.4142135623730950488) {
    m = m * 0.5;
    e += 1;
  }
  const double s = (m - 1.0) / (m + 1.0);
  const double s2 = s * s;
  // Horner from the highest term: sum_{k=0}^{12} s^(2k+1) / (2k+1)
  double acc = 1.0 / 25.0;
  for (int32_t k = 11; k >= 0; --k) acc = acc * s2 + 1.0 / double(2 * k + 1);
  return double(e) * kDetLn2 + 2.0 * s * acc;
}

AB_HD_INLINE double det_cbrt(double x) {
  using namespace det_math_detail;
  if (x == 0.0 || !(x == x)) return x;
  const bool negative = x < 0.0;
  double a0 = negative ? -x : x;
  // subnormal or tiny: scale by 2^300 (exact), and the result back by 2^-100
  const bool tiny = a0 < 1e-300;
  if (tiny) a0 = a0 * pow2i(300);
  const uint64_t bits = double_to_bits(a0);
  const int32_t e = int32_t((bits >> 52) & 0x7FFu) - 1023;
  const double m =
      bits_to_double((bits & 0x000FFFFFFFFFFFFFull) | (uint64_t(1023) << 52));  // [1, 2)
  // e = 3q + r with r in {0, 1, 2}
  const int32_t q = e >= 0 ? e / 3 : -((-e + 2) / 3);
  const int32_t r = e - 3 * q;
  const double a = m * pow2i(r);      // [1, 8)
  double y = 0.75 + a * (1.0 / 7.0);  // linear seed: within 0.3 of cbrt on [1, 8)
  for (int32_t it = 0; it < 7; ++it) y = (2.0 * y + a / (y * y)) * (1.0 / 3.0);
  double out = y * pow2i(q);
  if (tiny) out = out * pow2i(-100);
  return negative ? -out : out;
}

// sin and cos of x in double; see the header comment for the range and the method.
AB_HD_INLINE void det_sincos(double x, double* sin_out, double* cos_out) {
  if (!(x >= -1e6 && x <= 1e6)) {
    *sin_out = 0.0;
    *cos_out = 1.0;
    return;
  }
  constexpr double kTwoOverPi = 0.63661977236758134308;
  constexpr double kPiOver2Hi = 1.5707963267341256141662597656250;  // 33 significant bits
  constexpr double kPiOver2Lo = 6.0771005065061922e-11;             // pi / 2 - kPiOver2Hi
  const double kf = x * kTwoOverPi;
  const int64_t k = int64_t(kf >= 0.0 ? kf + 0.5 : kf - 0.5);
  const double r = (x - double(k) * kPiOver2Hi) - double(k) * kPiOver2Lo;
  const double r2 = r * r;
  // Horner from the highest term: sin r = r (1 - r^2/3! + ...), cos r = 1 - r^2/2! + ...
  double s = 1.0, c = 1.0;
  for (int32_t n = 9; n >= 1; --n) {
    s = 1.0 - s * r2 / double((2 * n) * (2 * n + 1));
    c = 1.0 - c * r2 / double((2 * n - 1) * (2 * n));
  }
  s = s * r;
  switch (int32_t(k & 3)) {
    case 0:
      *sin_out = s;
      *cos_out = c;
      break;
    case 1:
      *sin_out = c;
      *cos_out = -s;
      break;
    case 2:
      *sin_out = -s;
      *cos_out = -c;
      break;
    default:
      *sin_out = -c;
      *cos_out = s;
      break;
  }
}

}  // namespace aerobatch
