// The reports of a sweep, made from the full set of run records (those planned now and those
// already in runs.jsonl): the table of cells (mean cost +- 95 % CI over the successful runs,
// success rate, time per plan, nodes, edge checks), the paired comparisons over the runs where
// both planners succeeded (same map, world and seed: RRT - RRT*, RRT* - Informed RRT*), and
// summary.json holding both.
#pragma once

#include <cstdint>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "tools/cli/sweep_plan.h"
#include "tools/cli/sweep_records.h"

namespace aerobatch::cli {

struct SweepTotals {
  int64_t planned_now = 0;  // runs planned by this invocation
  // their batches' planning time (one process), or the cells' wall time on rank 0 (MPI ranks)
  double planning_ms_now = 0.0;
  int threads = 0;  // CPU threads per process (0 on the GPU)
  // rank 0's host time around the planning: building worlds, tree buffers, copies and the run
  // records in its batches (their time minus the planning), and storing every rank's records
  // (runs.jsonl and the in-memory table the reports come from)
  double batch_host_ms_now = 0.0, storing_ms_now = 0.0;
  // from the program's start to the first batch (parsing, checks, device start), and writing
  // the OMPL logs
  double setup_ms_now = 0.0, ompl_logs_ms_now = 0.0;
  // fused map batches only (SweepRunPlanner): plan_batch's host time before the planning, after
  // it and releasing its buffers, rank 0 waiting for a batch planned ahead, the batches' records
  double batch_before_ms_now = 0.0, batch_after_ms_now = 0.0, batch_release_ms_now = 0.0,
         waiting_ms_now = 0.0, records_ms_now = 0.0;
  // from the program's start to the summary (all but writing it and the process's exit)
  double to_summary_ms_now = 0.0;
};

// The summary object; prints the table and the comparisons to `table` unless it is null.
nlohmann::json sweep_summary(const SweepPlan& plan, const RunRecords& records,
                             const SweepTotals& totals, std::FILE* table);

}  // namespace aerobatch::cli
