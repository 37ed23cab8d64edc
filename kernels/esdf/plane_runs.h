// The plane-runs EDT's bookkeeping (envs/esdf_runs.cu), host and device: a world's occupancy as
// one bit a voxel, which z-planes it computes (those whose occupancy differs from the plane below:
// the planes of a forest or a maze below its tops repeat one another), which slot of shared memory
// holds each plane's passes 1 and 2, and where everything lies in a block's shared memory. Plain
// integer logic, so tests/test_plane_runs.cpp holds it to brute force on the CPU; the kernel's
// fields are checked on a GPU (GpuEquivalence).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "kernels/core/bits.h"
#include "kernels/core/host_device.h"
#include "kernels/esdf/cluster_layout.h"
#include "kernels/esdf/grid.h"

namespace aerobatch::plane_runs {

constexpr int kThreads = 512;   // a block's threads (one block a world)
constexpr int kMaxPlanes = 32;  // the computed-plane mask is one word
constexpr int kQuad = 4;        // passes 2 and 3 take 4 x-neighbours a thread as int16 halves
constexpr int kQuadTileX = 4, kQuadTileRows = 8;  // pass 2's warp tiles: 4 quads x 8 rows
constexpr int kPass2Units = 4;  // pass 2's tiles a warp at most: it runs in place, each lane
                                // holding its results until the whole plane has been read

// Bit k of the result: byte k of `w` (k < 4) is nonzero.
AB_HD_INLINE uint32_t nonzero_bits4(uint32_t w) {
  // each byte to 0 or 1 (its bits ORed into the low one), then one multiply gathers byte k's bit
  // into bit 24 + k: the other products land below bit 24 without carries or above bit 31
  uint32_t t = w | (w >> 4);
  t |= t >> 2;
  t |= t >> 1;
  t &= 0x01010101u;
  return (t * 0x01020408u) >> 24;
}

// Bit k of the result: byte k of the 16 bytes in words w0..w3 (w0 first, little-endian) nonzero.
AB_HD_INLINE uint32_t nonzero_bits16(uint32_t w0, uint32_t w1, uint32_t w2, uint32_t w3) {
  return nonzero_bits4(w0) | (nonzero_bits4(w1) << 4) | (nonzero_bits4(w2) << 8) |
         (nonzero_bits4(w3) << 12);
}

// The 32 bits of a plane's bit array (`words`, bit v % 32 of word v / 32 for voxel v of the
// plane) from bit `first` on, bit 0 of the result first. Reads words first / 32 and the one
// after it, so an array holds a word past its last bit.
AB_HD_INLINE uint32_t bits_from(const uint32_t* words, int32_t first) {
  const int32_t q = first >> 5, sh = first & 31;
  const uint64_t pair = uint64_t(words[q]) | (uint64_t(words[q + 1]) << 32);
  return uint32_t(pair >> sh);
}

// The slot (0, 1, ...) of plane z's passes: the computed planes at or below z, less one. Plane
// 0 is always computed; a repeated plane reads the slot of the computed plane below it.
AB_HD_INLINE int32_t slot_of(uint32_t computed, int32_t z) {
  return popc32(computed & bits_below(z + 1)) - 1;
}

// Pass 1 (along x) of one row by one thread, where a warp a row spent about 90 instructions a
// voxel on the warp-wide tables and the row's bookkeeping (Nsight Compute, 2026-12-25): for each
// x < nx in increasing order, put(x, d2, occupied) with d2 the squared distance (voxels^2) from
// voxel x to the nearest voxel of the other class in the row, no_seed where there is none (so
// d2 = min(no_seed, left^2, right^2), the portable pass's value). occ: the row's occupied voxels,
// kWords words, clear past nx (nx <= 32 kWords). The nearest other-class voxel on the left is
// the last one seen; on the right it is the lowest such bit above x in x's word, or the first
// such voxel of a later word.
template <int kWords, class Put>
AB_HD_INLINE void row_pass(const uint32_t (&occ)[kWords], int32_t nx, int32_t no_seed,
                           const Put& put) {
  constexpr int32_t kNone = 1 << 20;  // a position farther from any voxel than a row is long
  uint32_t free_bits[kWords];
  AB_UNROLL
  for (int w = 0; w < kWords; ++w) free_bits[w] = ~occ[w] & bits_below(nx - 32 * w);
  int32_t occ_after[kWords], free_after[kWords];  // the first of the class past word w
  int32_t oa = kNone, fa = kNone;
  AB_UNROLL
  for (int w = kWords - 1; w >= 0; --w) {
    occ_after[w] = oa;
    free_after[w] = fa;
    if (occ[w]) oa = 32 * w + lowest_bit32(occ[w]);
    if (free_bits[w]) fa = 32 * w + lowest_bit32(free_bits[w]);
  }
  int32_t last_occ = -kNone, last_free = -kNone;
  AB_UNROLL
  for (int c = 0; c < kWords; ++c) {
    const int32_t n = nx - 32 * c < 32 ? nx - 32 * c : 32;
    for (int32_t b = 0; b < n; ++b) {
      const int32_t x = 32 * c + b;
      const bool mine = ((occ[c] >> b) & 1u) != 0;
      if (mine)
        last_occ = x;
      else
        last_free = x;
      const int32_t left = mine ? last_free : last_occ;
      const uint32_t above = (mine ? free_bits[c] : occ[c]) & (~1u << b);
      const int32_t right =
          above ? 32 * c + lowest_bit32(above) : (mine ? free_after[c] : occ_after[c]);
      const int32_t d = x - left < right - x ? x - left : right - x;
      put(x, d < kNone / 2 ? d * d : no_seed, mine);
    }
  }
}

// Where a block's shared memory holds what (bytes from its start), for a grid and a number of
// slots. The bit planes are needed until pass 1 has read them; then their space holds the
// distance table (kDistanceTable floats).
struct RunsLayout {
  int32_t slots = 0;        // computed planes a world may have: more go to the cluster kernel
  int32_t bit_words = 0;    // words of a plane's bit array, one past its last bit included
  size_t bits_offset = 0;   // the nz bit planes (then the table)
  size_t slot_offsets = 0;  // per z: plane z's slot times the plane's quads (int32), the mask
  size_t bytes = 0;         // dynamic shared memory a block
};

// Whether the kernel's passes take this grid: planes of whole 16-byte words (the occupancy read
// as uint4, a 16-bit chunk of the bit planes each), nx a multiple of the quads, squared
// distances inside int16 halves, rows of at most 128 voxels (pass 1's four words), z-planes that
// fit the mask, and pass 2 in place with kPass2Units tiles a warp at most.
AB_HD_INLINE bool runs_grid_accepted(GridShape s) {
  const int64_t plane = int64_t(s.nx) * s.ny;
  if (s.nx <= 0 || s.ny <= 0 || s.nz <= 0) return false;
  if (plane % 16 != 0 || s.nx % kQuad != 0 || s.nx > 128 || s.nz > kMaxPlanes) return false;
  if (s.no_seed_squared() > 16383) return false;  // kPairMaxNoSeed
  const int64_t tiles = ((s.nx / kQuad + kQuadTileX - 1) / kQuadTileX) *
                        ((int64_t(s.ny) + kQuadTileRows - 1) / kQuadTileRows);
  return tiles <= int64_t(kPass2Units) * (kThreads / 32);
}

// The layout with as many slots as `budget` bytes of shared memory admit, up to nz and
// `max_slots` (0: none; 0 slots where the grid is not accepted or not even one fits).
inline RunsLayout runs_layout(GridShape s, size_t budget, int32_t max_slots) {
  RunsLayout l;
  if (!runs_grid_accepted(s)) return l;
  const size_t plane = size_t(s.nx) * s.ny;
  l.bit_words = int32_t((plane + 31) / 32 + 1);
  const size_t bits_bytes =
      std::max(size_t(s.nz) * size_t(l.bit_words) * 4u, size_t(edt_cluster::kDistanceTable) * 4u);
  const size_t fixed = (bits_bytes + 15) / 16 * 16 + size_t(kMaxPlanes + 4) * 4u;
  const size_t slot_bytes = plane * 2u;
  if (budget < fixed + slot_bytes) return l;
  int32_t slots = int32_t(std::min<size_t>((budget - fixed) / slot_bytes, size_t(s.nz)));
  if (max_slots > 0) slots = std::min(slots, max_slots);
  l.slots = slots;
  l.bits_offset = size_t(slots) * slot_bytes;  // a multiple of 32: plane % 16 == 0
  l.slot_offsets = l.bits_offset + (bits_bytes + 15) / 16 * 16;
  l.bytes = l.slot_offsets + size_t(kMaxPlanes + 4) * 4u;
  return l;
}

}  // namespace aerobatch::plane_runs
