// Who runs one env's planner body: SoloTeam (one thread) here, WarpTeam in planners/rrt_warp.cu,
// and the (value, index) order every team's reductions resolve ties in.
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"

namespace aerobatch {

// Who runs one env's planner. SoloTeam: one thread (the CPU backend, the portable CUDA path).
// A warp team (planners/rrt_warp.cu) splits the O(n) scans over the tree (nearest, near ball,
// best rescan) across its lanes; every lane holds the same copy of the scalar state and runs the
// same control flow (so all lanes must read the same values: sync() separates every write from
// the reads before and after it), and only the leader writes tree memory. Reductions are exact (min
// by value then index; ballot compaction in index order), so a team's result is bitwise the solo
// one.
struct SoloTeam {
  AB_HD_INLINE int32_t lane() const { return 0; }
  AB_HD_INLINE int32_t size() const { return 1; }
  AB_HD_INLINE bool leader() const { return true; }
  AB_HD_INLINE void sync() const {}
  // (*v, *i) = the smallest (v, i) pair over the team, by v then by i
  AB_HD_INLINE void min_pair(float*, int32_t*) const {}
  // this lane's rank among the lanes where pred holds (in lane order); *count = their number
  AB_HD_INLINE int32_t rank_of(bool pred, int32_t* count) const {
    *count = pred ? 1 : 0;
    return 0;
  }
  // bit l set where lane l's pred holds
  AB_HD_INLINE uint32_t ballot(bool pred) const { return pred ? 1u : 0u; }
  // the smallest v over the team
  AB_HD_INLINE uint32_t reduce_min(uint32_t v) const { return v; }
  AB_HD_INLINE float broadcast(float v) const { return v; }
  // v of lane src
  AB_HD_INLINE int32_t shfl(int32_t v, int32_t) const { return v; }
  AB_HD_INLINE float shfl(float v, int32_t) const { return v; }
  // the sum of v over lanes 0..lane
  AB_HD_INLINE int32_t inclusive_sum(int32_t v) const { return v; }
  // the lanes holding the same key as this one: this lane's rank among them, their number and
  // the lowest of them
  AB_HD_INLINE void peers(int32_t, int32_t* rank, int32_t* count, int32_t* leader) const {
    *rank = 0;
    *count = 1;
    *leader = 0;
  }
  // the number of lanes whose incl (non-decreasing over lanes) is <= t, at most size() - 1
  AB_HD_INLINE int32_t segment_of(int32_t, int32_t) const { return 0; }
  // slots 0..m-1 of (idx, dist) sorted by idx (distinct, in [0, key_bound)); false where the
  // team cannot. Here: insertion sort, any m
  AB_HD_INLINE bool sort_pairs(int32_t* idx, float* dist, int64_t base, int64_t ns, int32_t m,
                               int32_t /*key_bound*/) const {
    for (int32_t a = 1; a < m; ++a) {
      const int32_t ki = idx[base + a * ns];
      const float kd = dist[base + a * ns];
      int32_t b = a - 1;
      for (; b >= 0 && idx[base + b * ns] > ki; --b) {
        idx[base + (b + 1) * ns] = idx[base + b * ns];
        dist[base + (b + 1) * ns] = dist[base + b * ns];
      }
      idx[base + (b + 1) * ns] = ki;
      dist[base + (b + 1) * ns] = kd;
    }
    return true;
  }
};

// (v, i) < (bv, bi) by value, then index: the order every scan's ties resolve in
AB_HD_INLINE bool pair_less(float v, int32_t i, float bv, int32_t bi) {
  return v < bv || (v == bv && i < bi);
}

}  // namespace aerobatch
