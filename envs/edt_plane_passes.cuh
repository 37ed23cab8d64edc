// Device pieces that the fused CUDA signed EDTs share (envs/esdf_cluster.cu, envs/esdf_runs.cu):
// the entry a pass leaves in shared memory, pass 1 of one row from its occupancy as bit masks,
// and squared distances to signed metres, one voxel or a pack of neighbours at a time. The same
// operations in both kernels, so their fields are the same bits (GpuEquivalence checks each
// against the CPU's portable passes).
#pragma once

#include <cstdint>

#include "kernels/core/bits.h"
#include "kernels/esdf/cluster_layout.h"
#include "kernels/esdf/edt_line.h"
#include "kernels/esdf/edt_pair_search.h"

namespace aerobatch::edt_passes {

using edt_cluster::kDistanceTable;  // squared distances whose metres a table holds
constexpr uint16_t kOccupiedBit = 0x8000;

// A pass 1 or 2 result as shared memory stores it: class bit | value, or EdtPair16's encoding
// where the next pass runs on int16 halves.
__device__ __forceinline__ uint16_t entry(int32_t d2, bool occupied, bool pair_encoding) {
  if (pair_encoding) return EdtPair16::encode(d2, occupied);
  return uint16_t((occupied ? kOccupiedBit : 0) | d2);
}

// Pass 1 (along x) of one row, by a warp: lane `lane` writes the entries of x = 32 c + lane
// (c < kWords, x < nx) into `row`. occ_bits / free_bits: the row's occupied and free voxels as
// kWords 32-bit words, bit x % 32 of word x / 32, clear past nx; the same on every lane. For each
// word and class, the nearest voxel of that class in the words before and after it is the same
// for the whole warp, so a lane finds its nearest other-class voxel from its own word and one
// table entry a side, not by scanning every word.
template <int kWords>
__device__ __forceinline__ void pass1_row(const uint32_t (&occ_bits)[kWords],
                                          const uint32_t (&free_bits)[kWords], uint16_t* row,
                                          int nx, int lane, int32_t no_seed, bool pair_encoding) {
  uint32_t any_occ = 0, any_free = 0;
#pragma unroll
  for (int w = 0; w < kWords; ++w) any_occ |= occ_bits[w], any_free |= free_bits[w];
  if (any_occ == 0 || any_free == 0) {  // one class only (a quarter of a forest's rows): no seed
    const uint16_t e = entry(no_seed, any_occ != 0, pair_encoding);
#pragma unroll
    for (int c = 0; c < kWords; ++c)
      if (c * 32 + lane < nx) row[c * 32 + lane] = e;
    return;
  }
  // [w]: the nearest occupied / free position before word w and after it (-1: none)
  int occ_before[kWords], free_before[kWords];
  int occ_after[kWords], free_after[kWords];
  int ob = -1, fb = -1, oa = -1, fa = -1;
#pragma unroll
  for (int w = 0; w < kWords; ++w) {
    occ_before[w] = ob;
    free_before[w] = fb;
    if (occ_bits[w]) ob = w * 32 + 31 - __clz(occ_bits[w]);
    if (free_bits[w]) fb = w * 32 + 31 - __clz(free_bits[w]);
  }
#pragma unroll
  for (int w = kWords - 1; w >= 0; --w) {
    occ_after[w] = oa;
    free_after[w] = fa;
    if (occ_bits[w]) oa = w * 32 + __ffs(occ_bits[w]) - 1;
    if (free_bits[w]) fa = w * 32 + __ffs(free_bits[w]) - 1;
  }
#pragma unroll
  for (int c = 0; c < kWords; ++c) {
    const int x = c * 32 + lane;
    if (x >= nx) continue;
    const bool mine = (occ_bits[c] >> lane) & 1u;
    const uint32_t other = mine ? free_bits[c] : occ_bits[c];
    const uint32_t below = other & ((1u << lane) - 1u);
    const uint32_t above = other & ~((2u << lane) - 1u);  // 2u << 31 is 0: nothing above
    const int left = below ? c * 32 + 31 - __clz(below) : (mine ? free_before[c] : occ_before[c]);
    const int right = above ? c * 32 + __ffs(above) - 1 : (mine ? free_after[c] : occ_after[c]);
    int32_t d2 = no_seed;
    if (left >= 0) d2 = (x - left) * (x - left);
    if (right >= 0 && (right - x) * (right - x) < d2) d2 = (right - x) * (right - x);
    row[x] = entry(d2, mine, pair_encoding);
  }
}

// A squared distance and class to signed metres: signed_distance_m, or, where the block holds the
// table, its entry for the squared distances below kDistanceTable: the same floats (the table is
// filled by signed_distance_m, and the occupied side is the free side's negation in both),
// without a square root per voxel.
struct SignedMetres {
  const float* table;  // nullptr: none
  int32_t no_seed;
  float resolution_m, cap_m;
  __device__ float operator()(int32_t squared, bool occupied) const {
    return table != nullptr ? metres<true>(squared, occupied) : metres<false>(squared, occupied);
  }
  // kTable: the caller knows table is not null
  template <bool kTable>
  __device__ float metres(int32_t squared, bool occupied) const {
    if (kTable && squared < kDistanceTable) {
      const float d = table[squared];
      return occupied ? -d : d;
    }
    return signed_distance_m(squared, occupied, no_seed, resolution_m, cap_m);
  }
};

// The metres of a pack of 2 kWords voxels: `best`'s halves are their squared distances (plain
// values), `own`'s their entries in EdtPair16's encoding (for the class). kFast: to_m holds a
// table; a pack whose squared distances all lie inside it then reads its metres with no branch,
// the occupied halves' signs flipped (negation is exact).
template <int kWords, bool kFast>
__device__ __forceinline__ void pack_metres(const PackedWords<kWords>& best,
                                            const PackedWords<kWords>& own,
                                            const SignedMetres& to_m, float (&m)[2 * kWords]) {
  uint32_t top = best.w[0];
#pragma unroll
  for (int i = 1; i < kWords; ++i) top = pair16::max_u(top, best.w[i]);
  if (kFast && !pair16::any_greater(top, uint32_t(kDistanceTable - 1) * 0x10001u)) {
#pragma unroll
    for (int i = 0; i < kWords; ++i) {
      m[2 * i] = __uint_as_float(__float_as_uint(to_m.table[best.w[i] & 0xFFFFu]) ^
                                 ((own.w[i] << 16) & 0x80000000u));
      m[2 * i + 1] =
          __uint_as_float(__float_as_uint(to_m.table[best.w[i] >> 16]) ^ (own.w[i] & 0x80000000u));
    }
  } else {
#pragma unroll
    for (int i = 0; i < kWords; ++i) {
      m[2 * i] = to_m(int32_t(best.w[i] & 0xFFFFu), (own.w[i] & 0x8000u) != 0);
      m[2 * i + 1] = to_m(int32_t(best.w[i] >> 16), (own.w[i] & 0x80000000u) != 0);
    }
  }
}

}  // namespace aerobatch::edt_passes
