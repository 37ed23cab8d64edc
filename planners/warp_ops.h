// A 32-lane team's composite operations (the min pair, the sort of the near buffers), built from
// its primitives (ballot, reduce_min, shfl, sync) once for both teams that have 32 lanes: WarpTeam
// (planners/rrt_warp.cu), where the primitives are single instructions, and LockstepTeam
// (planners/lockstep_warp.h), where they are defined from their specification. So the CPU's
// emulated warps run the warp kernel's own code for these, not a restatement of what it computes.
#pragma once

#include <cstdint>

#include "kernels/core/bits.h"
#include "kernels/core/host_device.h"
#include "kernels/core/sampling.h"
#include "planners/plan_team.h"

namespace aerobatch {

// Unsigned keys in the order of the values: floats by <, with -0 and +0 one key (v not NaN), and
// int32 by <.
AB_HD_INLINE uint32_t float_order_key(float v) {
  const uint32_t b = sampling_detail::float_to_bits(v + 0.0f);  // -0 + 0 = +0
  return (b & 0x80000000u) != 0u ? ~b : b | 0x80000000u;
}
AB_HD_INLINE uint32_t int_order_key(int32_t i) { return uint32_t(i) ^ 0x80000000u; }

// (*v, *i) = the smallest (v, i) pair over the lanes, by v then by i (pair_less), and v as the
// lowest lane holding that pair has it. Two reductions, a ballot and a shuffle, against a
// butterfly's five rounds of two shuffles.
template <class Team>
AB_HD_INLINE void warp_min_pair(const Team& team, float* v, int32_t* i) {
  const uint32_t vk = float_order_key(*v), ik = int_order_key(*i);
  const uint32_t v_min = team.reduce_min(vk);
  const uint32_t i_min = team.reduce_min(vk == v_min ? ik : 0xFFFFFFFFu);
  const uint32_t holders = team.ballot(vk == v_min && ik == i_min);
  *v = team.shfl(*v, lowest_bit32(holders));  // some lane holds the pair
  *i = int32_t(i_min ^ 0x80000000u);
}

// One bit of an element's radix rank: h0, h1 the halves' ballots of the bit; eq0, eq1 the lanes
// whose elements agree with this one on the bits so far. Those among them with a 0 where this one
// has a 1 are below it.
AB_HD_INLINE void warp_rank_bit(bool bit, uint32_t h0, uint32_t h1, int32_t* rank, uint32_t* eq0,
                                uint32_t* eq1) {
  if (bit) {
    *rank += popc32(*eq0 & ~h0) + popc32(*eq1 & ~h1);
    *eq0 &= h0;
    *eq1 &= h1;
  } else {
    *eq0 &= ~h0;
    *eq1 &= ~h1;
  }
}

// Sorts near-buffer slots 0..m-1 (ids with their distances) by id; the ids are distinct and in
// [0, key_bound). Each element's rank is counted from ballots of the ids' bits, high to low
// (those lanes that agree with it so far and have a 0 where it has a 1 are below it), and the
// element is written to its rank: a ballot a bit per 32 elements, about 12 a half for 4,000 nodes,
// all independent of each other, where a bitonic network takes 15 (m <= 32) or 21 dependent rounds
// of four shuffles. Element e is lane e % 32's, in half e / 32. False for m > 64.
template <class Team>
AB_HD_INLINE bool warp_sort_pairs(const Team& team, int32_t* idx, float* dist, int64_t base,
                                  int64_t ns, int32_t m, int32_t key_bound) {
  if (m > 64) return false;
  if (m <= 1) return true;
  const int32_t l = team.lane();
  const bool has0 = l < m, has1 = 32 + l < m;
  const int32_t k0 = has0 ? idx[base + l * ns] : 0, k1 = has1 ? idx[base + (32 + l) * ns] : 0;
  const float d0 = has0 ? dist[base + l * ns] : 0.0f, d1 = has1 ? dist[base + (32 + l) * ns] : 0.0f;
  const bool two = m > 32;
  const uint32_t in0 = m >= 32 ? 0xFFFFFFFFu : (1u << m) - 1u;
  const uint32_t in1 = m >= 64 ? 0xFFFFFFFFu : two ? (1u << (m - 32)) - 1u : 0u;
  // eq_ah: the lanes whose half-h element agrees with this lane's element a on the bits so far
  uint32_t eq00 = in0, eq01 = in1, eq10 = in0, eq11 = in1;
  int32_t rank0 = 0, rank1 = 0;
  int32_t bits = 0;
  while (bits < 31 && ((key_bound - 1) >> bits) != 0) ++bits;
  for (int32_t b = bits - 1; b >= 0; --b) {
    const bool bit0 = ((k0 >> b) & 1) != 0, bit1 = ((k1 >> b) & 1) != 0;
    const uint32_t h0 = team.ballot(bit0);
    const uint32_t h1 = two ? team.ballot(bit1) : 0u;
    warp_rank_bit(bit0, h0, h1, &rank0, &eq00, &eq01);
    warp_rank_bit(bit1, h0, h1, &rank1, &eq10, &eq11);
  }
  team.sync();  // every lane has read its slots before any is overwritten
  if (has0) {
    idx[base + rank0 * ns] = k0;
    dist[base + rank0 * ns] = d0;
  }
  if (has1) {
    idx[base + rank1 * ns] = k1;
    dist[base + rank1 * ns] = d1;
  }
  return true;
}

}  // namespace aerobatch
