// Device pieces of the fused CUDA signed EDTs (envs/esdf_cluster.cu, envs/esdf_runs.cu): squared
// distances to signed metres, one voxel or a pack of neighbours at a time, which both kernels
// use, so their fields are the same bits (GpuEquivalence checks each against the CPU's portable
// passes); and the entry a pass leaves in shared memory in either of the cluster kernel's
// encodings (the plane-runs kernel always stores EdtPair16's, entry(..., true)).
#pragma once

#include <cstdint>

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
