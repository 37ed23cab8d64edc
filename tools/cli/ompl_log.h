// OMPL benchmark logs of a sweep, in the text format of ompl::tools::Benchmark::saveResultsToStream
// (OMPL's doc/markdown/benchmark.md gives its grammar), which ompl_benchmark_statistics.py turns
// into the SQLite database that Planner Arena reads:
//
//   ompl_benchmark_statistics.py DIR/*.log -d sweep.db
//
// That script reads one experiment per file, so each map is one file, DIR/<map>.log (':' of a
// family map F:N becomes '-': forest-64.log), one planner per cell and one run per run record.
//
// What the fields mean here (the mapping from our records to OMPL's properties):
//   time REAL           plan_ms / 1000: the batch's wall time over its size (amortised)
//   solved BOOLEAN      success; status ENUM: 6 "Exact solution", 4 "Timeout" (the iteration
//                       budget ran out first), OMPL's PlannerStatus numbering
//   solution length REAL, solution segments INTEGER   the cost and waypoints - 1 (solved only)
//   graph states INTEGER  nodes; iterations, rewires, edge checks, distance queries, first
//                       solution iteration INTEGER; world and seed INTEGER identify the run
//   progress            one sample per improvement of the best cost: best cost REAL, iterations
//                       INTEGER and time REAL = the run's time * iteration / iterations run (the
//                       planner does not time improvements; iterations are its clock)
//   seconds per run     no time limit exists (runs end at the iteration budget): the longest run
//   MB per run          the planner memory one run takes (plan_batch_bytes of one plan)
//   common properties   the planner's parameters; use_k_nearest (OMPL's RRTstar name) is 1 with
//                       --near k-nearest for a rewiring planner, k_scale is --k-scale
// Timing fields (time, progress time, the seconds lines, "Starting at") differ between runs of
// the same sweep; everything else is a function of the run records.
#pragma once

#include <ostream>
#include <string>

#include "tools/cli/sweep_plan.h"
#include "tools/cli/sweep_records.h"

namespace aerobatch::cli {

struct OmplLogContext {
  std::string host;        // "Running on"
  std::string started_at;  // "Starting at", ISO 8601
  std::string setup;       // the multi-line setup text (the command's fields)
  int threads = 0;
};

std::string ompl_log_path(const SweepPlan& plan, const SweepMap& m);

// Writes the experiment of map plan.maps[map]: the records of its cells that `records` holds.
void write_ompl_log(std::ostream& out, const SweepPlan& plan, size_t map, const RunRecords& records,
                    const OmplLogContext& ctx);

}  // namespace aerobatch::cli
