// What a warp whose lanes refill pays in lockstep, simulated on the host: 32 lanes take items
// (edges, rays) in the given order, each lane the next one as soon as its own ends, advancing
// `steps_a_round` steps a round; a round costs the most steps any lane takes in it. The
// refilling kernels (planners/edge_check_lanes.cu, the render's DepthKernel::kLanes) run this
// schedule with one warp's lanes; across warps the counter interleaves them, which this ignores.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

namespace aerobatch::bench {

struct LaneLockstep {
  int32_t steps_a_round = 0;
  double lockstep_steps = 0, rounds = 0;  // per 32 items
};

// cost[i]: item i's steps (at least 1 is charged: an item takes a round to start and end)
inline LaneLockstep simulate_refilling_lanes(const std::vector<int32_t>& cost,
                                             int32_t steps_a_round) {
  const int64_t n = int64_t(cost.size());
  LaneLockstep out;
  out.steps_a_round = steps_a_round;
  if (n == 0) return out;
  std::vector<int32_t> lane(32, 0);
  int64_t next = 0, rounds = 0;
  double total = 0.0;
  const auto refill = [&](int32_t& r) {
    r = next < n ? std::max(1, cost[size_t(next)]) : 0;
    if (next < n) ++next;
  };
  for (int32_t& r : lane) refill(r);
  for (bool busy = true; busy;) {
    int32_t m = 0;
    for (int32_t& r : lane) {
      if (r == 0) continue;
      const int32_t step = std::min(r, steps_a_round);
      m = std::max(m, step);
      r -= step;
      if (r == 0) refill(r);
    }
    busy = std::any_of(lane.begin(), lane.end(), [](int32_t r) { return r > 0; });
    total += m;
    ++rounds;
  }
  out.lockstep_steps = 32.0 * total / double(n);
  out.rounds = 32.0 * double(rounds) / double(n);
  return out;
}

}  // namespace aerobatch::bench
