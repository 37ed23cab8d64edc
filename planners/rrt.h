// Batched RRT / RRT* / Informed RRT* (planners/rrt_kernel.h has the algorithm and its
// conventions): one independent tree per env, all envs advancing together in one parallel_for.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "envs/maps/named_maps.h"
#include "envs/world_batch.h"
#include "host/backend.h"
#include "kernels/esdf/grid.h"
#include "planners/plan_events.h"
#include "planners/rrt_kernel.h"

namespace aerobatch {

enum class PlannerKind : int32_t { kRrt = 0, kRrtStar, kInformed };

const char* planner_name(PlannerKind k);  // "rrt", "rrtstar", "informed"
// Throws InputError(field, quoted(name), "rrt, rrtstar or informed").
PlannerKind parse_planner(const std::string& name, const std::string& field = "--planners");
// params with rewire / informed set for `kind` (other fields kept)
PlannerParams params_for(PlannerKind kind, PlannerParams base = PlannerParams());

// mu for the radius: the free volume, floored by the volume of the sampling box.
double radius_volume_m3(double free_volume_m3, Vec3 box_lo_m, Vec3 box_hi_m);

// How the CUDA backend maps plans to threads (results are bitwise the same for all).
enum class PlanKernel {
  kAuto,    // kWarp on the cuda backend (3.2x kThread on the 120,000-plan sweep on an H100,
            // bitwise equal: bench/RESULTS.md), kThread on the cpu
  kThread,  // one thread per plan (parallel_for), trees node-major so a warp's plans coalesce
  kWarp,    // CUDA only: one warp per plan, the tree scans split over its lanes, trees env-major
  // CPU only: the warp kernel's body on warps emulated in lockstep (planners/lockstep_warp.h),
  // to check its team code without a GPU: plan e's lanes run forward, in reverse or shuffled
  // between collectives (e mod 3), so a read that no collective separates from another lane's
  // write shows as a result that differs from kThread's, and lanes that diverge throw
  // LockstepDivergence. About 40x kThread's time on x86-64 (bench/RESULTS.md).
  kLockstep,
};

struct PlanResult {
  PlanStats stats;
  std::vector<Vec3> path;             // start ... solution node (stats.n_waypoints points)
  std::vector<HistoryEntry> history;  // each improvement of the best cost, in order
};

struct PlanBatchResult {
  std::vector<PlanResult> runs;  // one per problem
  double wall_ms = 0.0;          // the batch's planning time (host clock, after synchronisation)
  // the host's time in plan_batch before the planning (checks, the trees' buffers, uploads) and
  // after it (the copies back, the runs' paths and histories)
  double before_ms = 0.0, after_ms = 0.0;
  // PlanKernel::kLockstep only: the emulated warps' collectives (lanes meeting) by operation,
  // summed over the plans; where the warp body's lanes meet, a count to rank places by, not a time
  std::vector<std::pair<std::string, int64_t>> lockstep_collectives;
};

// Plans every problem of `problems` against env problems[i].world of `worlds` (which lives on
// `backend`). Throws InputError for parameters out of range or a world index outside the batch.
PlanBatchResult plan_batch(Backend backend, const EsdfBatchView& worlds,
                           const std::vector<PlanProblem>& problems, const PlannerParams& params,
                           PlanKernel kernel = PlanKernel::kAuto);

// The same, and the event logs of the problems `events` names (planners/plan_events.h), one per
// named problem in its order, into *logs (cleared first; null: logged but not fetched). Logging
// never changes a result: every run is bitwise the one plan_batch gives without it.
PlanBatchResult plan_batch(Backend backend, const EsdfBatchView& worlds,
                           const std::vector<PlanProblem>& problems, const PlannerParams& params,
                           const PlanEventRequest& events, std::vector<PlanEventLog>* logs,
                           PlanKernel kernel = PlanKernel::kAuto);

// Planners mixed in one launch: problem i runs with `params` but as planner kinds[i] (its rewire
// and informed flags; kinds.size() == problems.size(), else InputError). Each run is bitwise the
// one plan_batch(..., params_for(kinds[i], params)) gives for it alone: envs never interact.
PlanBatchResult plan_batch(Backend backend, const EsdfBatchView& worlds,
                           const std::vector<PlanProblem>& problems, const PlannerParams& params,
                           const std::vector<PlannerKind>& kinds,
                           PlanKernel kernel = PlanKernel::kAuto);

// Backend bytes plan_batch needs for n_plans problems: check it before opening any output.
// Throws InputError(field, value, ...) when the size overflows 64 bits.
uint64_t plan_batch_bytes(int64_t n_plans, const PlannerParams& params, const std::string& field,
                          const std::string& value);

// The problem of a named map for one run seed: its start and goal, the box of voxel centres as the
// sampling box, world 0, stream index 0, mu = free voxels * res^3 floored by the box volume.
PlanProblem problem_for_map(const MapWorld& w, uint64_t seed);

// One problem per env of a family batch: env e plans in world e from its scenario's start to its
// goal, sampling the box of voxel centres, with RandomStream index = the world's index within its
// family (so world k's run is the same whatever batch it was generated and planned in), and
// mu = the world's free volume floored by the box volume.
std::vector<PlanProblem> problems_for_batch(const WorldBatch& batch, uint64_t seed);

// Throws InputError naming the parameter that is out of range.
void validate_planner_params(const PlannerParams& p);

namespace detail {
#if AEROBATCH_WITH_CUDA
void plan_warp_cuda(const RrtBody& body, int64_t n);  // planners/rrt_warp.cu
#endif
// planners/rrt_lockstep.cpp; returns the collectives of all plans by operation
std::vector<std::pair<std::string, int64_t>> plan_lockstep_cpu(const RrtBody& body, int64_t n);
// RrtBody::near_chunk of the warp kernels (CUDA and lockstep): AEROBATCH_NEAR_CHECKS=serial
// checks near-set edges one at a time, to time NearChecks against; unset or chunked, a warp's
// worth at once. Throws InputError naming the variable for any other value.
int32_t near_chunk_from_environment();
}  // namespace detail

}  // namespace aerobatch
