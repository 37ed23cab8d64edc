// Planning a subset of one cell's runs as one batch: the worlds it needs (a named map, or the range
// of family worlds the runs touch, kept while the next cell can reuse them) and the JSON record of
// each run, in the order asked for.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "envs/maps/named_maps.h"
#include "envs/world_batch.h"
#include "tools/cli/sweep_plan.h"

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

struct CellRuns {
  std::vector<nlohmann::json> runs;  // one per run asked for, in that order
  double wall_ms = 0.0;              // the batch's planning time
};

// Plans runs `runs` (indices into cell `c`, see SweepPlan) in one batch.
CellRuns plan_cell_runs(const SweepPlan& plan, const SweepCell& c, const std::vector<int64_t>& runs,
                        SweepWorlds& worlds);

}  // namespace aerobatch::cli
