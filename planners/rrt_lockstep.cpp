// PlanKernel::kLockstep: the warp kernel's body (planners/rrt_warp.cu) on warps emulated on the
// CPU (planners/lockstep_warp.h), a warp per plan, the plans on the OpenMP threads.
#include <omp.h>

#include <array>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "host/parallel_failure.h"
#include "planners/lockstep_warp.h"
#include "planners/rrt.h"
#include "planners/rrt_kernel.h"

namespace aerobatch::detail {

LaneOrder lockstep_lane_order(int64_t e) {
  switch (e % 3) {
    case 0: return forward_lanes();
    case 1: return reverse_lanes();
    default: return shuffled_lanes(uint64_t(e));
  }
}

std::vector<std::pair<std::string, int64_t>> plan_lockstep_cpu(const RrtBody& body_in, int64_t n) {
  RrtBody body = body_in;
  body.near_chunk = near_chunk_from_environment();
  ParallelFailure failure;
  std::array<int64_t, LockstepWarp::kOps> by_op{};  // integer sums: any threads' order
#pragma omp parallel
  {
    std::array<int64_t, LockstepWarp::kOps> mine{};
    std::unique_ptr<LockstepWarp> warp;  // a thread's, made inside a guard: its stacks may not fit
#pragma omp for schedule(dynamic, 1)
    for (int64_t e = 0; e < n; ++e) {
      failure.guard(e, [&] {
        if (!warp) warp = std::make_unique<LockstepWarp>();
        warp->run(
            [&](const LockstepTeam& team) {
              if (body.params.cell_memo)
                body.run<true>(e, team);
              else
                body.run<false>(e, team);
            },
            lockstep_lane_order(e));
        for (int32_t o = 0; o < LockstepWarp::kOps; ++o)
          mine[size_t(o)] += warp->collectives_by_op()[size_t(o)];
      });
    }
#pragma omp critical(aerobatch_lockstep_counts)
    for (int32_t o = 0; o < LockstepWarp::kOps; ++o) by_op[size_t(o)] += mine[size_t(o)];
  }
  failure.rethrow_if_failed();
  std::vector<std::pair<std::string, int64_t>> out;
  for (int32_t o = 0; o < LockstepWarp::kOps; ++o)
    out.emplace_back(LockstepWarp::op_name(LockstepWarp::Op(o)), by_op[size_t(o)]);
  return out;
}

}  // namespace aerobatch::detail
