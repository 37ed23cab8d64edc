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

// The bits of a word strictly below / above position k (k may lie outside the word).
AB_HD_INLINE uint32_t bits_below(int32_t k) {
  return k <= 0 ? 0u : (k >= 32 ? ~0u : (1u << k) - 1u);
}
AB_HD_INLINE uint32_t bits_above(int32_t k) {
  return k < 0 ? ~0u : (k >= 31 ? 0u : ~((2u << k) - 1u));
}

}  // namespace aerobatch
