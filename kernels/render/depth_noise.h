// Depth sensor noise: distance-dependent Gaussian-like noise, pixel dropout and quantisation, all
// off by default (every parameter 0), all from counter-based random numbers so that a pixel's
// noise depends only on (seed, env, frame, camera, pixel), never on the batch, the backend or the
// thread mapping.
//
// Streams. Per (seed, env, frame) a 64-bit key is drawn from RandomStream{seed,
// kPurposeDepthFrame} at index env, draw frame; that key seeds RandomStream{key,
// kPurposeDepthPixel}, whose index is the pixel's number within the env,
// (camera * height + v) * width + u, and whose draws 0 and 1 give 8 words per pixel:
//   words 0..5  twelve 16-bit uniforms for the normal sample, low half first;
//   word 6      the dropout uniform (24 bits);   word 7  unused.
//
// The normal sample (no log or cos on a result path: library versions differ CPU vs GPU) is
// Irwin-Hall: the sum of 12 uniforms minus 6. Each uniform sits on the 2^16 midpoints
// (2k + 1) / 2^17, so the mean is exactly 0.5 and the sum is an integer over 2^17 that float holds
// exactly: z = (2 K + 12 - 6 * 2^17) / 2^17 with K the sum of the 12 integers k. z has mean 0,
// variance 1 - 2^-32, support [-6, 6] (a true normal exceeds 6 sigma with probability 2e-9) and
// excess kurtosis -0.1: tails lighter than Gaussian, adequate for a sensor model.
#pragma once

#include <cmath>
#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/core/philox.h"
#include "kernels/core/sampling.h"

namespace aerobatch {

enum DepthNoisePurpose : uint32_t {
  kPurposeDepthFrame = 0x44465241u,  // "DFRA": per (env, frame) keys
  kPurposeDepthPixel = 0x44504958u,  // "DPIX": per pixel draws
};

struct DepthNoiseParams {
  // sigma(d) = sigma_at_zero_m + sigma_growth_per_m * d^2, d the true value (depth or range), m
  float sigma_at_zero_m = 0.0f;
  float sigma_growth_per_m = 0.0f;
  float dropout_probability = 0.0f;  // a valid return is replaced by "no return" this often
  float quantisation_step_m = 0.0f;  // values are rounded to multiples of this (0: off)
  uint64_t seed = 0;

  AB_HD_INLINE bool random() const {
    return sigma_at_zero_m > 0.0f || sigma_growth_per_m > 0.0f || dropout_probability > 0.0f;
  }
};

// The stream of one (env, frame)'s pixels.
AB_HD_INLINE RandomStream depth_pixel_stream(uint64_t seed, uint64_t env_index, uint32_t frame) {
  const Philox4x32Counter k = RandomStream{seed, kPurposeDepthFrame}.draw4(env_index, frame);
  const uint64_t key = (uint64_t(k.v[1]) << 32) | k.v[0];
  return RandomStream{key, kPurposeDepthPixel};
}

// Irwin-Hall approximation of N(0, 1) from six words (twelve 16-bit halves); exact in float.
AB_HD_INLINE float irwin_hall_normal(Philox4x32Counter a, Philox4x32Counter b) {
  const uint32_t words[6] = {a.v[0], a.v[1], a.v[2], a.v[3], b.v[0], b.v[1]};
  int32_t k_sum = 0;
  for (int i = 0; i < 6; ++i) k_sum += int32_t(words[i] & 0xFFFFu) + int32_t(words[i] >> 16);
  const int32_t numerator = 2 * k_sum + 12 - 6 * 131072;  // |numerator| < 2^20: exact in float
  return float(numerator) * (1.0f / 131072.0f);
}

struct DepthPixelNoise {
  float normal = 0.0f;     // approximately N(0, 1)
  float dropout_u = 0.0f;  // uniform in [0, 1)
};

AB_HD_INLINE DepthPixelNoise depth_pixel_noise(const RandomStream& pixels, uint64_t pixel) {
  const Philox4x32Counter a = pixels.draw4(pixel, 0), b = pixels.draw4(pixel, 1);
  DepthPixelNoise n;
  n.normal = irwin_hall_normal(a, b);
  n.dropout_u = uniform_float(b.v[2]);
  return n;
}

// value + sigma(true_value) * normal, then quantised (round half up to a multiple of the step).
AB_HD_INLINE float apply_depth_noise(const DepthNoiseParams& p, float true_value_m, float normal) {
  float value = true_value_m;
  if (p.sigma_at_zero_m > 0.0f || p.sigma_growth_per_m > 0.0f) {
    const float sigma = p.sigma_at_zero_m + p.sigma_growth_per_m * (true_value_m * true_value_m);
    value = value + sigma * normal;
  }
  if (p.quantisation_step_m > 0.0f)
    value = floorf(value / p.quantisation_step_m + 0.5f) * p.quantisation_step_m;
  return value;
}

}  // namespace aerobatch
