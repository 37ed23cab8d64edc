// A field load policy that reads a cell's two +x corners, the floats p[0] and p[1], through the
// one aligned block of 4 (or 2) floats that holds p[0], plus p[1] alone where p[0] is the block's
// last float. A sample then asks the memory system for about 5 (or 6) loads instead of 8, and the
// two +x corners,
// which nearly always share a 32-byte sector, for one request instead of two: the edge checker
// is bound by L2 requests (bench/RESULTS.md, session 24's profile), not by bytes. The values are
// the plain loads' floats, so every result is the same bit for bit.
//
// The block read may touch up to three floats on either side of the pair; they are inside the
// allocation when aligned_pair_loads_fit(batch) holds (the tensor starts on 16 bytes and its
// float count is a multiple of 4), which the caller must check before choosing this policy.
#pragma once

#include <cstdint>
#include <cstring>
#include <type_traits>
#include <utility>

#include "kernels/core/host_device.h"
#include "kernels/esdf/grid.h"

namespace aerobatch {

// kFloats: the block's width, 4 (16 bytes: one load for three pairs in four) or 2 (8 bytes: one
// in two, fewer registers).
template <int kFloats>
struct AlignedPairLoadOf {
  static_assert(kFloats == 2 || kFloats == 4, "blocks of 2 or 4 floats");
  AB_HD_INLINE float operator()(const float* p) const { return *p; }
  AB_HD_INLINE void pair(const float* p, float& a, float& b) const {
    constexpr uintptr_t kMask = uintptr_t(kFloats * 4 - 1);
    const uintptr_t u = reinterpret_cast<uintptr_t>(p);
    const unsigned r = unsigned(u >> 2) & unsigned(kFloats - 1);  // p[0]'s place in its block
    const void* block = reinterpret_cast<const void*>(u & ~kMask);
    float q[kFloats];
#if defined(__CUDA_ARCH__)
    if constexpr (kFloats == 4) {
      const float4 v = __ldg(static_cast<const float4*>(block));
      q[0] = v.x, q[1] = v.y, q[2] = v.z, q[3] = v.w;
    } else {
      const float2 v = __ldg(static_cast<const float2*>(block));
      q[0] = v.x, q[1] = v.y;
    }
#else
    std::memcpy(q, block, sizeof q);
#endif
    if constexpr (kFloats == 4) {
      a = r == 0 ? q[0] : (r == 1 ? q[1] : (r == 2 ? q[2] : q[3]));
      b = r == 0 ? q[1] : (r == 1 ? q[2] : q[3]);
    } else {
      a = r == 0 ? q[0] : q[1];
      b = q[1];
    }
    // p[0] ends its block: p[1] is the next block's first float, a load only where needed
    if (r == unsigned(kFloats - 1)) b = p[1];
  }
};
using AlignedPairLoad = AlignedPairLoadOf<4>;

// Whether AlignedPairLoadOf may read batch v's tensor: every aligned block it touches lies inside.
AB_HD_INLINE bool aligned_pair_loads_fit(const EsdfBatchView& v) {
  const uintptr_t base = reinterpret_cast<uintptr_t>(v.distance_m);
  return v.distance_m && base % 16u == 0u && (v.n_envs * v.shape.voxels()) % 4 == 0;
}

namespace esdf_field_detail {

// A Load with pair(p, a, b): EsdfEnvField reads each cell's +x corners through it.
template <class Load, class = void>
struct HasPairLoad : std::false_type {};
template <class Load>
struct HasPairLoad<Load, decltype(void(std::declval<const Load&>().pair(
                             std::declval<const float*>(), std::declval<float&>(),
                             std::declval<float&>())))> : std::true_type {};

}  // namespace esdf_field_detail

}  // namespace aerobatch
