// Philox4x32-10 counter-based RNG (Salmon et al., "Parallel random numbers: as easy as 1, 2, 3",
// SC 2011; the Random123 reference) and the keyed stream every kernel draws from.
//
// Counter-based means the i-th random block is a pure function of (counter, key): no state to
// carry, split or advance, so any thread can jump straight to its own draws. Only 32-bit integer
// ops and 32x32->64 multiplies are used, so host and device produce identical bits.
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"

namespace aerobatch {

struct Philox4x32Counter {
  uint32_t v[4];
};

struct Philox4x32Key {
  uint32_t v[2];
};

namespace philox_detail {

// Round multipliers and Weyl key increments from the paper (golden ratio, sqrt(3) - 1).
constexpr uint32_t kMul0 = 0xD2511F53u;
constexpr uint32_t kMul1 = 0xCD9E8D57u;
constexpr uint32_t kWeyl0 = 0x9E3779B9u;
constexpr uint32_t kWeyl1 = 0xBB67AE85u;
constexpr int kRounds = 10;

// High and low halves of the 64-bit product a * b.
AB_HD_INLINE void mul_hi_lo(uint32_t a, uint32_t b, uint32_t* hi, uint32_t* lo) {
#if defined(__CUDA_ARCH__)
  // Same value as the portable path; the intrinsic just avoids a 64-bit multiply.
  *hi = __umulhi(a, b);
  *lo = a * b;
#else
  const uint64_t product = static_cast<uint64_t>(a) * static_cast<uint64_t>(b);
  *hi = static_cast<uint32_t>(product >> 32);
  *lo = static_cast<uint32_t>(product);
#endif
}

AB_HD_INLINE Philox4x32Counter round(Philox4x32Counter ctr, Philox4x32Key key) {
  uint32_t hi0, lo0, hi1, lo1;
  mul_hi_lo(kMul0, ctr.v[0], &hi0, &lo0);
  mul_hi_lo(kMul1, ctr.v[2], &hi1, &lo1);
  Philox4x32Counter out;
  out.v[0] = hi1 ^ ctr.v[1] ^ key.v[0];
  out.v[1] = lo1;
  out.v[2] = hi0 ^ ctr.v[3] ^ key.v[1];
  out.v[3] = lo0;
  return out;
}

}  // namespace philox_detail

// One Philox4x32-10 block: 10 rounds, with the key bumped between consecutive rounds.
AB_HD_INLINE Philox4x32Counter philox4x32_10(Philox4x32Counter ctr, Philox4x32Key key) {
  ctr = philox_detail::round(ctr, key);
  for (int r = 1; r < philox_detail::kRounds; ++r) {
    key.v[0] += philox_detail::kWeyl0;
    key.v[1] += philox_detail::kWeyl1;
    ctr = philox_detail::round(ctr, key);
  }
  return ctr;
}

// A keyed random stream: the reproducibility contract of the whole project.
//
//   key     = { uint32(seed), uint32(seed >> 32) }
//   counter = { uint32(index), uint32(index >> 32), purpose, draw }
//   draw4(index, draw) = philox4x32_10(counter, key)
//
// `seed` is the run seed, `purpose` names what the numbers are for (so e.g. start sampling and
// obstacle placement never share bits), `index` is the logical item (episode, sample, agent) and
// `draw` counts blocks taken for that item. Because the output depends on nothing else, no
// result depends on batch size, thread mapping, launch order or backend (CPU vs CUDA).
struct RandomStream {
  uint64_t seed;
  uint32_t purpose;

  AB_HD_INLINE Philox4x32Counter draw4(uint64_t index, uint32_t draw) const {
    const Philox4x32Key key = {{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32)}};
    const Philox4x32Counter ctr = {
        {static_cast<uint32_t>(index), static_cast<uint32_t>(index >> 32), purpose, draw}};
    return philox4x32_10(ctr, key);
  }
};

}  // namespace aerobatch
