#include "tools/cli/sweep_records.h"

#include <fstream>
#include <stdexcept>

#include "host/error.h"
#include "host/parallel_failure.h"

namespace aerobatch::cli {

RunRecord record_of(const nlohmann::json& j) {
  RunRecord r;
  r.success = j.at("success").get<bool>();
  r.cost = r.success ? j.at("cost").get<double>() : 0.0;
  r.plan_ms = j.at("plan_ms").get<double>();
  r.iterations = j.at("iterations").get<int64_t>();
  r.nodes = j.at("nodes").get<int64_t>();
  r.rewires = j.at("rewires").get<int64_t>();
  r.edge_checks = j.at("edge_checks").get<int64_t>();
  r.distance_queries = j.at("distance_queries").get<int64_t>();
  r.first_solution_iteration = j.at("first_solution_iteration").get<int64_t>();
  r.path_points = int64_t(j.at("path").size());
  for (const auto& h : j.at("history"))
    r.history.emplace_back(h.at(0).get<int64_t>(), h.at(1).get<double>());
  return r;
}

RunKey key_of_record(const nlohmann::json& j) {
  // runs of named maps carry no world: they have one
  const uint64_t world = j.contains("world") ? j.at("world").get<uint64_t>() : 0;
  return RunKey{j.at("map").get<std::string>(), j.at("planner").get<std::string>(), world,
                j.at("seed").get<uint64_t>()};
}

std::vector<std::pair<RunKey, RunRecord>> records_of_lines(const std::vector<std::string>& lines) {
  std::vector<std::pair<RunKey, RunRecord>> out(lines.size());
  ParallelFailure failure;
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < int64_t(lines.size()); ++i) {
    failure.guard(i, [&] {
      const nlohmann::json j = nlohmann::json::parse(lines[size_t(i)]);
      out[size_t(i)] = {key_of_record(j), record_of(j)};
    });
  }
  failure.rethrow_if_failed();
  return out;
}

uint64_t read_runs(const std::string& path, const SweepPlan& plan, RunRecords& records) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  int64_t line_no = 0;
  uint64_t complete = 0;  // bytes of the lines that end in '\n'
  while (std::getline(in, line)) {
    ++line_no;
    // a last line without its newline is a write cut short (a killed process): not a run
    if (in.eof()) break;
    complete += line.size() + 1;
    if (line.empty()) continue;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
      if (j.at("iters").get<int64_t>() != plan.base.iterations)
        throw InputError("--iters", plan.iters_text,
                         "the budget of the runs in " + path + " (" +
                             std::to_string(j.at("iters").get<int64_t>()) + ")");
      // runs written before --near existed planned with the ball
      const std::string near = j.value("near", std::string("ball"));
      if (near != plan.near_name())
        throw InputError("--near", plan.near_name(),
                         "the near set of the runs in " + path + " (" + near + ")");
      // and, for k-nearest, the same k(n): runs written before k_scale was recorded used 1.1
      const float k_scale = float(j.value("k_scale", 1.1));
      if (plan.base.k_nearest && k_scale != plan.base.k_scale)
        throw InputError(
            "--k-scale", aerobatch::number_text(plan.base.k_scale),
            "the k scale of the runs in " + path + " (" + aerobatch::number_text(k_scale) + ")");
      records[key_of_record(j)] = record_of(j);
    } catch (const nlohmann::json::exception&) {
      throw InputError(path, "line " + std::to_string(line_no),
                       "one JSON run object per line (as written by aerobatch sweep)");
    }
  }
  return complete;
}

}  // namespace aerobatch::cli
