// Turns raw Philox bits into uniform floats, boxes and unit-ball points.
//
// Everything here uses integer ops and single IEEE-rounded + - * / sqrt, so CPU and GPU give
// bitwise-identical samples. On the device the explicit _rn intrinsics keep that true even if a
// translation unit is built with FMA contraction or fast math; on the host the project builds with
// -ffp-contract=off, which this header relies on.
#pragma once

#include <cmath>
#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/core/philox.h"
#include "kernels/core/vec3.h"

namespace aerobatch {

// The project's 3-vector, under the name the sampling API is written against, so samples feed
// straight into Vec3 code.
using SampleFloat3 = Vec3;

namespace sampling_detail {

// Single correctly rounded operations: never fused, never approximated.
AB_HD_INLINE float add_rn(float a, float b) {
#if defined(__CUDA_ARCH__)
  return __fadd_rn(a, b);
#else
  return a + b;
#endif
}

AB_HD_INLINE float sub_rn(float a, float b) {
#if defined(__CUDA_ARCH__)
  return __fsub_rn(a, b);
#else
  return a - b;
#endif
}

AB_HD_INLINE float mul_rn(float a, float b) {
#if defined(__CUDA_ARCH__)
  return __fmul_rn(a, b);
#else
  return a * b;
#endif
}

AB_HD_INLINE float div_rn(float a, float b) {
#if defined(__CUDA_ARCH__)
  return __fdiv_rn(a, b);
#else
  return a / b;
#endif
}

AB_HD_INLINE float sqrt_rn(float a) {
#if defined(__CUDA_ARCH__)
  return __fsqrt_rn(a);
#else
  return std::sqrt(a);
#endif
}

AB_HD_INLINE uint32_t float_to_bits(float f) {
#if defined(__CUDA_ARCH__)
  return __float_as_uint(f);
#else
  uint32_t bits;
  __builtin_memcpy(&bits, &f, sizeof(bits));  // <cstring> is off limits in kernel headers
  return bits;
#endif
}

AB_HD_INLINE float bits_to_float(uint32_t bits) {
#if defined(__CUDA_ARCH__)
  return __uint_as_float(bits);
#else
  float f;
  __builtin_memcpy(&f, &bits, sizeof(f));
  return f;
#endif
}

}  // namespace sampling_detail

// Largest float strictly below x, for finite x or +inf (nextafter(x, -inf) without libm, which
// is not guaranteed identical or even available in device code). NaN in, unspecified out.
AB_HD_INLINE float next_float_down(float x) {
  const uint32_t bits = sampling_detail::float_to_bits(x);
  if ((bits & 0x7FFFFFFFu) == 0u) return sampling_detail::bits_to_float(0x80000001u);  // +-0
  // Positive floats order like their bit patterns; negative ones like their magnitudes.
  return sampling_detail::bits_to_float((bits & 0x80000000u) ? bits + 1u : bits - 1u);
}

// Uniform in [0, 1) on the 2^24 multiples of 2^-24: exact, since a 24-bit integer and a power of
// two are both representable. Keeps the top 24 bits, the finest evenly spaced float grid on [0, 1).
AB_HD_INLINE float uniform_float(uint32_t bits) {
  return sampling_detail::mul_rn(static_cast<float>(bits >> 8), 1.0f / 16777216.0f);
}

// Uniform in [0, 1) on the 2^53 multiples of 2^-53 (exact, as above).
AB_HD_INLINE double uniform_double(uint32_t hi, uint32_t lo) {
  const uint64_t bits = (static_cast<uint64_t>(hi) << 32) | lo;
  return static_cast<double>(bits >> 11) * (1.0 / 9007199254740992.0);
}

// Uniform in [lo, hi), for finite lo < hi with finite hi - lo. lo + (hi - lo) * u can round up to
// exactly hi (e.g. lo = 1, hi = 2, u = 1 - 2^-24 ties to even at 2); such results are pulled back
// to the largest float below hi so the half-open contract holds. The result is never below lo
// because (hi - lo) * u >= 0 and rounding is monotone.
AB_HD_INLINE float uniform_in(float lo, float hi, uint32_t bits) {
  using namespace sampling_detail;
  const float value = add_rn(lo, mul_rn(sub_rn(hi, lo), uniform_float(bits)));
  return value < hi ? value : next_float_down(hi);
}

// Uniform in the axis-aligned box [lo, hi) per axis, from bits.v[0..2] (v[3] is left unused).
AB_HD_INLINE SampleFloat3 uniform_in_box(SampleFloat3 lo, SampleFloat3 hi, Philox4x32Counter bits) {
  return SampleFloat3{uniform_in(lo.x, hi.x, bits.v[0]), uniform_in(lo.y, hi.y, bits.v[1]),
                      uniform_in(lo.z, hi.z, bits.v[2])};
}

// Rejection from the cube accepts with probability pi/6 ~ 0.5236, so 32 attempts all fail with
// probability 0.4764^32 ~ 5e-11 < 1e-10.
constexpr uint32_t kBallMaxAttempts = 32;

// Uniform in the closed unit ball |p| <= 1, by rejection from the cube [-1, 1)^3.
//
// Attempt a (0-based) uses s.draw4(index, first_draw + a), lanes v[0..2] for x, y, z, and is
// accepted when x*x + y*y + z*z <= 1 as evaluated in float (this exact operation order), so the
// sample is a pure function of (s, index, first_draw). *draws_used (if non-null) receives the
// number of draws consumed, a + 1 for the accepted attempt, or kBallMaxAttempts on failure; a
// caller taking several samples from one index should advance first_draw by it. Draw numbers
// wrap modulo 2^32.
//
// Bias: if all kBallMaxAttempts fail (p < 1e-10) the last candidate is projected onto the sphere,
// p / sqrt(|p|^2), so that rare sample lies on the boundary (up to rounding) instead of inside.
AB_HD_INLINE SampleFloat3 uniform_in_unit_ball(const RandomStream& s, uint64_t index,
                                               uint32_t first_draw, uint32_t* draws_used) {
  using namespace sampling_detail;
  SampleFloat3 p = {0.0f, 0.0f, 0.0f};
  float radius_sq = 0.0f;
  for (uint32_t attempt = 0; attempt < kBallMaxAttempts; ++attempt) {
    const Philox4x32Counter bits = s.draw4(index, first_draw + attempt);
    // -1 + 2u is exact: a multiple of 2^-23 below 1 in magnitude always fits in 24 bits.
    p = SampleFloat3{uniform_in(-1.0f, 1.0f, bits.v[0]), uniform_in(-1.0f, 1.0f, bits.v[1]),
                     uniform_in(-1.0f, 1.0f, bits.v[2])};
    radius_sq = add_rn(add_rn(mul_rn(p.x, p.x), mul_rn(p.y, p.y)), mul_rn(p.z, p.z));
    if (radius_sq <= 1.0f) {
      if (draws_used) *draws_used = attempt + 1u;
      return p;
    }
  }
  if (draws_used) *draws_used = kBallMaxAttempts;
  // radius_sq > 1 here, so the division is safe.
  const float inv_radius = div_rn(1.0f, sqrt_rn(radius_sq));
  return SampleFloat3{mul_rn(p.x, inv_radius), mul_rn(p.y, inv_radius), mul_rn(p.z, inv_radius)};
}

}  // namespace aerobatch
