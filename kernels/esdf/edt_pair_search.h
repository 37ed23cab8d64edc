// A later pass of the exact EDT on two (or four) neighbouring lines at once, as the 16-bit halves
// of 32-bit words: Hopper's DPX instructions add and take a min or max of both halves in one
// instruction, so a probe of the outward search (envs/esdf_cluster.cu) costs one load, one XOR and
// one add-max for two voxels, where the one-voxel search spends about eight instructions on a
// probe.
//
// Encoding of a half (EdtPair16): the squared distance F (voxels^2, 0 <= F <= kPairMaxNoSeed) to
// the nearest voxel of the other class so far, stored as F for a free voxel and as ~F (bit 15
// set) for an occupied one. A voxel of class c reads entry e as `e ^ mask(c)`: F where e is of
// class c, a negative int16 where e is a seed of c's field (the other class). max(t + k^2, k^2)
// is then f(p) + k^2 with f = 0 at seeds, so no per-probe class test is needed.
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"

namespace aerobatch {

// Largest squared distance the halves carry: F + k^2 <= 2 * 16383 stays inside int16.
constexpr int32_t kPairMaxNoSeed = 16383;

struct EdtPair16 {
  static AB_HD_INLINE uint16_t encode(int32_t squared, bool occupied) {
    return occupied ? uint16_t(~uint32_t(squared)) : uint16_t(squared);
  }
  static AB_HD_INLINE bool occupied(uint16_t e) { return (e & 0x8000u) != 0; }
  static AB_HD_INLINE int32_t value(uint16_t e) {
    return occupied(e) ? int32_t(uint16_t(~e)) : int32_t(e);
  }
  // both halves of a word of entries `class bit 15 | value` (the cluster kernel's planes) in
  // this encoding: an occupied half's value bits inverted
  static AB_HD_INLINE uint32_t from_class_bit(uint32_t pair) {
    return pair ^ (((pair & 0x80008000u) >> 15) * 0x7FFFu);
  }
  // 0xFFFF in each half whose voxel is occupied: XORed with an entry, it reads that half's field
  static AB_HD_INLINE uint32_t class_mask(uint32_t pair) {
#if defined(__CUDA_ARCH__)
    // one PRMT: each byte the sign of its half's high byte (selector nibbles 8 | byte)
    uint32_t m;
    asm("prmt.b32 %0, %1, 0, 0xBB99;" : "=r"(m) : "r"(pair));
    return m;
#else
    return ((pair & 0x80008000u) >> 15) * 0xFFFFu;
#endif
  }
};

namespace pair16 {

#if defined(__CUDA_ARCH__)
// per int16 half: max(a + b, c)
__device__ __forceinline__ uint32_t add_max(uint32_t a, uint32_t b, uint32_t c) {
  return __viaddmax_s16x2(a, b, c);
}
// per int16 half: min(a, b, c)
__device__ __forceinline__ uint32_t min3(uint32_t a, uint32_t b, uint32_t c) {
  return __vimin3_s16x2(a, b, c);
}
// per int16 half: max(min(a, b), 0)
__device__ __forceinline__ uint32_t min_relu(uint32_t a, uint32_t b) {
  return __vimin_s16x2_relu(a, b);
}
// per uint16 half: max(a, b)
__device__ __forceinline__ uint32_t max_u(uint32_t a, uint32_t b) { return __vmaxu2(a, b); }
// per 16-bit half: a - b, wrapping
__device__ __forceinline__ uint32_t sub(uint32_t a, uint32_t b) { return __vsub2(a, b); }
// some uint16 half of a is greater than the same half of b
__device__ __forceinline__ bool any_greater(uint32_t a, uint32_t b) { return __vmaxu2(a, b) != b; }
#else
inline int32_t lo(uint32_t v) { return int16_t(uint16_t(v)); }
inline int32_t hi(uint32_t v) { return int16_t(uint16_t(v >> 16)); }
inline uint32_t join(int32_t l, int32_t h) {
  return uint32_t(uint16_t(int16_t(l))) | (uint32_t(uint16_t(int16_t(h))) << 16);
}
inline int32_t max2(int32_t a, int32_t b) { return a > b ? a : b; }
inline int32_t min2(int32_t a, int32_t b) { return a < b ? a : b; }
// the same operations as the device's, int16 sums wrapping as theirs do
inline uint32_t add_max(uint32_t a, uint32_t b, uint32_t c) {
  return join(max2(int16_t(lo(a) + lo(b)), lo(c)), max2(int16_t(hi(a) + hi(b)), hi(c)));
}
inline uint32_t min3(uint32_t a, uint32_t b, uint32_t c) {
  return join(min2(min2(lo(a), lo(b)), lo(c)), min2(min2(hi(a), hi(b)), hi(c)));
}
inline uint32_t min_relu(uint32_t a, uint32_t b) {
  return join(max2(min2(lo(a), lo(b)), 0), max2(min2(hi(a), hi(b)), 0));
}
inline uint32_t sub(uint32_t a, uint32_t b) {
  return ((a - b) & 0xFFFFu) | (((a >> 16) - (b >> 16)) << 16);
}
inline uint32_t max_u(uint32_t a, uint32_t b) {
  const uint32_t l = uint32_t(max2(int32_t(a & 0xFFFFu), int32_t(b & 0xFFFFu)));
  const uint32_t h = uint32_t(max2(int32_t(a >> 16), int32_t(b >> 16)));
  return l | (h << 16);
}
inline bool any_greater(uint32_t a, uint32_t b) {
  return (a & 0xFFFFu) > (b & 0xFFFFu) || (a >> 16) > (b >> 16);
}
#endif

}  // namespace pair16

// kWords words of EdtPair16 halves: 2 kWords neighbouring lines searched together.
template <int kWords>
struct alignas(4 * kWords) PackedWords {  // aligned: one load of all kWords
  uint32_t w[kWords];
};

// Lower bounds of a line's field, per half and for either class of the voxel that reads it:
// min_p f(p) over the whole line, f read as a free voxel reads it (`free`) and as an occupied one
// does (`occupied`); seeds of the class read 0. No probe at distance k can then give less than
// floor + k^2, so a search may stop there as well as at k^2 (packed_line_search).
template <int kWords>
struct PackedFloors {
  PackedWords<kWords> free, occupied;
  // the floor of each half for the class its own voxel has (mask: EdtPair16::class_mask)
  AB_HD_INLINE PackedWords<kWords> for_class(const PackedWords<kWords>& mask) const {
    PackedWords<kWords> f;
    AB_UNROLL
    for (int i = 0; i < kWords; ++i)
      f.w[i] = (free.w[i] & ~mask.w[i]) | (occupied.w[i] & mask.w[i]);
    return f;
  }
};

// PackedFloors of a line of n positions `stride` apart, read as packed_line_search reads it.
template <int kWords, class Line>
AB_HD_INLINE PackedFloors<kWords> packed_line_floors(const Line& line, int n, int stride) {
  PackedFloors<kWords> f;
  AB_UNROLL
  for (int i = 0; i < kWords; ++i) f.free.w[i] = f.occupied.w[i] = 0x7FFF7FFFu;
  for (int q = 0; q < n * stride; q += stride) {
    const PackedWords<kWords> e = line(q);
    AB_UNROLL
    for (int i = 0; i < kWords; ++i) {  // a seed of the class reads negative: relu makes it 0
      f.free.w[i] = pair16::min_relu(f.free.w[i], e.w[i]);
      f.occupied.w[i] = pair16::min_relu(f.occupied.w[i], ~e.w[i]);
    }
  }
  return f;
}

// Whether the floored packed_line_search from an entry `own` returns its own values before any
// probe, on whatever line and at whatever position: every half's own value lies within 1 of its
// class's floor, so no probe (at k >= 1: floor + k^2 or more) can lower it. The search ends
// there by this same test at k = 1.
template <int kWords>
AB_HD_INLINE bool packed_search_settled(const PackedWords<kWords>& own,
                                        const PackedFloors<kWords>& floors) {
  uint32_t top = 0;
  AB_UNROLL
  for (int i = 0; i < kWords; ++i) {
    const uint32_t mask = EdtPair16::class_mask(own.w[i]);
    const uint32_t lower = (floors.free.w[i] & ~mask) | (floors.occupied.w[i] & mask);
    top = pair16::max_u(top, pair16::sub(own.w[i] ^ mask, lower));
  }
  return !pair16::any_greater(top, 0x10001u);
}

namespace detail {

template <int kWords, bool kFloored, class Line>
AB_HD_INLINE PackedWords<kWords> packed_line_search(const Line& line,
                                                    const PackedWords<kWords>& own, int u, int n,
                                                    int stride,
                                                    const PackedFloors<kWords>* floors) {
  int below = u * stride, above = below;
  const int last = (n - 1) * stride;
  PackedWords<kWords> mask, best, lower;  // lower: each half's floor for its own class
  AB_UNROLL
  for (int i = 0; i < kWords; ++i) {
    mask.w[i] = EdtPair16::class_mask(own.w[i]);
    best.w[i] = own.w[i] ^ mask.w[i];
  }
  if constexpr (kFloored) lower = floors->for_class(mask);
  const int reach = u > n - 1 - u ? u : n - 1 - u;
  uint32_t k2 = 0;
  for (int k = 1; k <= reach; ++k) {
    k2 += uint32_t(2 * k - 1) * 0x10001u;  // k^2 in both halves
    // what a half may still gain: best - floor (best never falls below the floor), or best
    uint32_t top = kFloored ? pair16::sub(best.w[0], lower.w[0]) : best.w[0];
    AB_UNROLL
    for (int i = 1; i < kWords; ++i)
      top = pair16::max_u(top, kFloored ? pair16::sub(best.w[i], lower.w[i]) : best.w[i]);
    if (!pair16::any_greater(top, k2)) break;
    below -= stride;
    above += stride;
    const PackedWords<kWords> b = line(below > 0 ? below : 0);
    const PackedWords<kWords> a = line(above < last ? above : last);
    AB_UNROLL
    for (int i = 0; i < kWords; ++i)
      best.w[i] = pair16::min3(pair16::add_max(b.w[i] ^ mask.w[i], k2, k2),
                               pair16::add_max(a.w[i] ^ mask.w[i], k2, k2), best.w[i]);
  }
  return best;
}

}  // namespace detail

// For every half of the kWords words at position u of a line of n positions `stride` apart
// (`line(q)` reads the PackedWords at offset q, a multiple of the stride; the halves are
// EdtPair16 entries of 2 kWords neighbouring lines): min_p f(p) + (u - p)^2 over its line, f read
// in the class of that half's own voxel, searched outward from u and stopped once k^2 is no
// smaller than every half's best. Probes past an end are clamped to it (as the one-voxel search
// does: the end then counts at a larger distance than it already did). Offsets step by the
// stride rather than being multiplied out per probe. The result's halves are plain values,
// without class bits.
template <int kWords, class Line>
AB_HD_INLINE PackedWords<kWords> packed_line_search(const Line& line, int u, int n, int stride) {
  return detail::packed_line_search<kWords, false>(line, line(u * stride), u, n, stride, nullptr);
}

// The same search, stopped once floor + k^2 is no smaller than every half's best (floors: the
// line's packed_line_floors). On a line whose field barely varies, as a z-column of a forest or
// an empty world, it stops at the first step instead of walking the line (bench/RESULTS.md).
template <int kWords, class Line>
AB_HD_INLINE PackedWords<kWords> packed_line_search(const Line& line, int u, int n, int stride,
                                                    const PackedFloors<kWords>& floors) {
  return detail::packed_line_search<kWords, true>(line, line(u * stride), u, n, stride, &floors);
}

// The same two searches with the entry at u given (`own`, what line(u * stride) reads), for a
// caller that needs it too: its class bits, say, without loading it again.
template <int kWords, class Line>
AB_HD_INLINE PackedWords<kWords> packed_line_search(const Line& line,
                                                    const PackedWords<kWords>& own, int u, int n,
                                                    int stride) {
  return detail::packed_line_search<kWords, false>(line, own, u, n, stride, nullptr);
}
template <int kWords, class Line>
AB_HD_INLINE PackedWords<kWords> packed_line_search(const Line& line,
                                                    const PackedWords<kWords>& own, int u, int n,
                                                    int stride,
                                                    const PackedFloors<kWords>& floors) {
  return detail::packed_line_search<kWords, true>(line, own, u, n, stride, &floors);
}

}  // namespace aerobatch
