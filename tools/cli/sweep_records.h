// The run records of a sweep: what each line of DIR/runs.jsonl says that the reports need (the
// table, the paired comparisons, the OMPL benchmark log), kept compactly for every run of a sweep,
// and the reading of an existing runs.jsonl for --resume.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "tools/cli/sweep_plan.h"

namespace aerobatch::cli {

struct RunRecord {
  bool success = false;
  double cost = 0.0;  // metres; 0 when not solved
  double plan_ms = 0.0;
  int64_t iterations = 0, nodes = 0, rewires = 0, edge_checks = 0, distance_queries = 0;
  int64_t first_solution_iteration = -1;
  int64_t path_points = 0;
  std::vector<std::pair<int64_t, double>> history;  // (iteration, best cost) of each improvement
};

using RunRecords = std::map<RunKey, RunRecord>;

// Throws nlohmann::json::exception when a field is missing or of the wrong type.
RunRecord record_of(const nlohmann::json& run);
RunKey key_of_record(const nlohmann::json& run);

// The key and record of each line, parsed on all the CPU's threads, in the lines' order. Throws
// std::runtime_error with the first (lowest) bad line's error.
std::vector<std::pair<RunKey, RunRecord>> records_of_lines(const std::vector<std::string>& lines);

// Reads DIR/runs.jsonl into `records`. Throws InputError naming the file and line for a line that
// is not a run object, naming --iters when a run's budget differs from `plan`'s and --near when its
// near set does (a run without "near" is a ball run). A last line without its newline (a process
// killed while writing it) is left out; returns the bytes of the complete lines, where appending
// must continue.
uint64_t read_runs(const std::string& path, const SweepPlan& plan, RunRecords& records);

}  // namespace aerobatch::cli
