// The cluster EDT's bookkeeping of a world's z-planes (envs/esdf_cluster.cu), host and device:
// which planes a block computes rather than copies, how its warps walk their rows and tiles, and
// how the balanced form deals a world's computed planes to the cluster's blocks. Plain integer
// logic, so tests/test_edt_cluster_planes.cpp holds it to brute force on the CPU; the kernel's
// results are checked on a GPU (GpuEquivalence).
#pragma once

#include <cstdint>

#include "kernels/core/bits.h"
#include "kernels/core/host_device.h"

namespace aerobatch::cluster_planes {

// The highest position at or below p (0 <= p < 32) whose bit of `marked` is clear; -1 if none.
AB_HD_INLINE int32_t clear_at_or_below(uint32_t marked, int32_t p) {
  const uint32_t clear = ~marked & (p == 31 ? ~0u : (2u << p) - 1u);
  return clear ? highest_bit32(clear) : -1;
}

// The plane after p (p = -1: the first) that passes 1 and 2 compute, not copy (bit q of
// `repeats`: plane q repeats the plane below it); >= the block's planes past the last. Bits of
// `repeats` lie below the block's planes (at most 32 where any is set).
AB_HD_INLINE int32_t next_computed_plane(uint32_t repeats, int32_t p) {
  if (repeats == 0) return p + 1;
  const uint32_t after = ~repeats & ~bits_below(p + 1);
  return after ? lowest_bit32(after) : 32;
}

// A warp's units (rows, tiles) of the planes passes 1 and 2 compute: units a + na * b of a plane
// (a < na, b < nb), dealt to the warps in turn over the computed planes laid end to end (warp w
// takes units w, w + step, ...). Carries instead of a division per unit, and a repeated plane
// costs no iteration: the loops over every plane spent 12 % of the kernel's instructions on the
// units of copied planes (Nsight Compute, H100, 2026-12-22).
struct ComputedUnits {
  int32_t a, b = 0, plane;
  AB_HD_INLINE ComputedUnits(uint32_t repeats, int32_t first, int32_t na, int32_t nb)
      : a(first), plane(next_computed_plane(repeats, -1)) {
    settle(repeats, na, nb);
  }
  AB_HD_INLINE void advance(uint32_t repeats, int32_t step, int32_t na, int32_t nb) {
    a += step;
    settle(repeats, na, nb);
  }
  AB_HD_INLINE void settle(uint32_t repeats, int32_t na, int32_t nb) {
    while (a >= na) {
      a -= na;
      if (++b < nb) continue;
      b = 0;
      plane = next_computed_plane(repeats, plane);
    }
  }
};

// k / d for 0 <= k < 32 and 1 <= d <= 16 by a multiply: magic = ceil(65536 / d) errs by less
// than 32 / 65536 of a unit, below the 1 / 16 that k / d's fraction stays short of 1.
struct SmallDivisor {
  int32_t magic;
  AB_HD_INLINE explicit SmallDivisor(int32_t d) : magic((65535 + d) / d) {}
  AB_HD_INLINE int32_t quotient(int32_t k) const { return (k * magic) >> 16; }
};

// ClusterVariant::balance_planes: a world's computed planes (bit z of `computed`; plane 0 always
// is) dealt to the cluster's `blocks` blocks in turn, the k-th computed plane to block k % blocks
// in its slot k / blocks, so that no block computes more than one plane beyond another.
struct BalancedPlanes {
  uint32_t computed;
  int32_t blocks;
  SmallDivisor by_blocks;
  AB_HD_INLINE BalancedPlanes(uint32_t computed_planes, int32_t n_blocks)
      : computed(computed_planes), blocks(n_blocks), by_blocks(n_blocks) {}
  // the planes block `rank` computes
  AB_HD_INLINE int32_t count(int32_t rank) const {
    const int32_t n = popc32(computed);
    return n > rank ? by_blocks.quotient(n - 1 - rank) + 1 : 0;
  }
  // the plane block `rank` computes in `slot` (< count(rank))
  AB_HD_INLINE int32_t plane(int32_t rank, int32_t slot) const {
    uint32_t m = computed;
    for (int32_t k = 0; k < rank + slot * blocks; ++k) m &= m - 1;
    return lowest_bit32(m);
  }
  // the ordinal among the computed planes of the one whose values plane z holds: the highest
  // computed plane at or below z (0 <= z < 32)
  AB_HD_INLINE int32_t ordinal(int32_t z) const {
    return popc32(computed & (z == 31 ? ~0u : (2u << z) - 1u)) - 1;
  }
  AB_HD_INLINE int32_t owner(int32_t k) const { return k - by_blocks.quotient(k) * blocks; }
  AB_HD_INLINE int32_t slot(int32_t k) const { return by_blocks.quotient(k); }
};

// ClusterVariant::own_planes_first, where a world has no more computed planes (bit z of
// `computed`) than the cluster has blocks: a block that staged a computed plane (its planes are
// [rank * planes_per_block, (rank + 1) * planes_per_block)) computes its lowest, and the k-th of
// the blocks with none takes the k-th lowest of the planes left, so that every computed plane goes
// to one block. Worked out a block a lane, in two steps around two warp collectives: lane b holds
// block b's staged computed planes (own_computed), the warp ORs their lowest bits (taken) and
// ballots the blocks with none (without), then lane b finds block b's plane (-1: none).
AB_HD_INLINE uint32_t own_computed(uint32_t computed, int32_t lane, int32_t blocks,
                                   int32_t planes_per_block) {
  if (lane >= blocks) return 0u;
  return computed & bits_below((lane + 1) * planes_per_block) &
         ~bits_below(lane * planes_per_block);
}
AB_HD_INLINE int32_t own_first_plane_of_lane(uint32_t computed, uint32_t own, uint32_t taken,
                                             uint32_t without, int32_t lane, int32_t blocks) {
  if (own != 0) return lowest_bit32(own);
  if (lane >= blocks) return -1;
  return nth_set_bit32(computed & ~taken, popc32(without & bits_below(lane)));
}

}  // namespace aerobatch::cluster_planes
