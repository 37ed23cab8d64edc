// Planning a subset of one cell's runs as one batch: the worlds it needs (a named map, or the range
// of family worlds the runs touch, kept while the next cell can reuse them) and the JSON record of
// each run, in the order asked for.
#pragma once

#include <cstdint>
#include <future>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "envs/maps/named_maps.h"
#include "envs/world_batch.h"
#include "planners/rrt.h"
#include "tools/cli/sweep_plan.h"
#include "tools/cli/sweep_records.h"

namespace aerobatch::cli {

// The worlds of the map being planned, reused across that map's cells.
class SweepWorlds {
 public:
  explicit SweepWorlds(const SweepPlan& plan) : plan_(plan) {}
  // problems of runs `runs` of cell `c`, building the worlds they need (on plan.backend)
  std::vector<PlanProblem> problems(const SweepCell& c, const std::vector<int64_t>& runs);
  EsdfBatchView view() const;

 private:
  const SweepPlan& plan_;
  size_t map_ = SIZE_MAX;
  uint64_t first_ = 0, end_ = 0;  // family worlds first..end-1 held in batch_
  std::unique_ptr<MapWorld> named_;
  std::unique_ptr<WorldBatch> batch_;
};

// The runs asked for, in that order, as runs.jsonl lines and as the records the reports keep: both
// made on all the CPU's threads, and the JSON objects they come from freed there too (freeing
// 10,000 runs' objects on one thread took 0.1 s a cell).
struct CellRuns {
  std::vector<std::string> lines;
  std::vector<std::pair<RunKey, RunRecord>> records;
  double wall_ms = 0.0;  // the batch's planning time
};

// Plans runs `runs` (indices into cell `c`, see SweepPlan) in one batch.
CellRuns plan_cell_runs(const SweepPlan& plan, const SweepCell& c, const std::vector<int64_t>& runs,
                        SweepWorlds& worlds);

// This process's share of every cell, planned cell by cell in the sweep's order. With
// SweepPlan::fuse_maps (the default on the CUDA backend) the cells of a named map are planned
// together, as one batch with a planner kind per
// run (plan_batch): a cell's seeds alone leave most of the GPU idle, a map's 3 x seeds fill it
// (17x the throughput at 10,000 seeds, bench/RESULTS.md). The first cell asked for plans the
// map's shares and keeps the other cells' records until they are asked for. Every record is the
// one the cell alone gives, but for plan_ms: the map batch's time per run, the same for every
// planner of the map. Family maps, and --batch cell, plan each cell alone.
//
// With SweepPlan::plan_ahead (the default on the CUDA backend) the next named map's batch is
// planned on a second host thread as soon as this one is collected, so the GPU plans while the
// host builds and stores this map's records. A batch's results do not depend on when it runs. At
// most one batch is in flight, and it is collected before any other world is built.
class SweepRunPlanner {
 public:
  // shares[c]: the run indices of cell c this process plans (empty: none)
  SweepRunPlanner(const SweepPlan& plan, std::vector<std::vector<int64_t>> shares);
  CellRuns cell(size_t c);
  // the planning time of every batch planned so far (plan_batch's wall_ms)
  double planning_ms() const { return planning_ms_; }
  // host time of the named maps' batches, each a sum over the batches so far: in plan_batch
  // before the planning (checks, buffers, uploads), after it (copies back) and releasing its
  // buffers (on the second thread for a batch planned ahead, so on the critical path); rank 0
  // waiting for a batch planned ahead; building the batches' records
  double batch_before_ms() const { return batch_before_ms_; }
  double batch_after_ms() const { return batch_after_ms_; }
  double batch_release_ms() const { return batch_release_ms_; }
  double waiting_ms() const { return waiting_ms_; }
  double records_ms() const { return records_ms_; }

 private:
  // a named map's batch: the cells planned together (map-major, from the first asked for)
  struct MapBatch {
    std::vector<size_t> group;
    PlanBatchResult result;
    double call_ms = 0.0;  // plan_batch's whole call, its buffers' release included
  };
  // plans a map batch, timing the whole call
  static MapBatch plan_map_batch(const SweepPlan& plan, const EsdfBatchView& view,
                                 std::vector<size_t> group,
                                 const std::vector<PlanProblem>& problems,
                                 const std::vector<PlannerKind>& kinds);
  // the cells of c's map from c on with a share, and their problems and planner kinds
  std::vector<size_t> map_group(size_t c, std::vector<PlanProblem>* problems,
                                std::vector<PlannerKind>* kinds);
  // starts planning the next named map after c's map on another thread (nothing if none)
  void prefetch_after(size_t c);
  // waits for the batch in flight, starts the next one, and keeps the records of its cells
  void collect_ahead();
  // the batch's records: c's returned, its other cells' kept in ready_
  CellRuns records(MapBatch& batch, size_t c);

  const SweepPlan& plan_;
  std::vector<SweepCell> cells_;
  std::vector<std::vector<int64_t>> shares_;
  SweepWorlds worlds_;
  std::map<size_t, CellRuns> ready_;  // planned with an earlier cell of the same map
  double planning_ms_ = 0.0, batch_before_ms_ = 0.0, batch_after_ms_ = 0.0, batch_release_ms_ = 0.0,
         waiting_ms_ = 0.0, records_ms_ = 0.0;
  size_t next_cell_ = SIZE_MAX;  // the first cell of the batch in flight
  std::future<MapBatch> next_;
};

}  // namespace aerobatch::cli
