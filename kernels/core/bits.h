// Bit counts and scans of 32-bit words on the host and the device: the CUDA intrinsics in device
// code, the GCC / Clang builtins on the host (the same results), so that the bookkeeping built on
// them is tested on the CPU.
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"

namespace aerobatch {

AB_HD_INLINE int32_t popc32(uint32_t m) {
#if defined(__CUDA_ARCH__)
  return __popc(m);
#else
  return __builtin_popcount(m);
#endif
}

AB_HD_INLINE int32_t lowest_bit32(uint32_t m) {  // m != 0
#if defined(__CUDA_ARCH__)
  return __ffs(int32_t(m)) - 1;
#else
  return __builtin_ctz(m);
#endif
}

AB_HD_INLINE int32_t highest_bit32(uint32_t m) {  // m != 0
#if defined(__CUDA_ARCH__)
  return 31 - __clz(int32_t(m));
#else
  return 31 - __builtin_clz(m);
#endif
}

// The position of the (n + 1)-th lowest set bit of m (n >= 0), -1 where m has n or fewer.
AB_HD_INLINE int32_t nth_set_bit32(uint32_t m, int32_t n) {
#if defined(__CUDA_ARCH__)
  const uint32_t at = __fns(m, 0u, n + 1);
  return at == 0xFFFFFFFFu ? -1 : int32_t(at);
#else
  for (int32_t k = 0; k < n && m != 0; ++k) m &= m - 1;
  return m != 0 ? int32_t(__builtin_ctz(m)) : -1;
#endif
}

// The bits of a word strictly below / above position k (k may lie outside the word).
AB_HD_INLINE uint32_t bits_below(int32_t k) {
  return k <= 0 ? 0u : (k >= 32 ? ~0u : (1u << k) - 1u);
}
AB_HD_INLINE uint32_t bits_above(int32_t k) {
  return k < 0 ? ~0u : (k >= 31 ? 0u : ~((2u << k) - 1u));
}

}  // namespace aerobatch
