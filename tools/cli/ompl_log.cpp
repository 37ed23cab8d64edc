#include "tools/cli/ompl_log.h"

#include <omp.h>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <vector>

#include "host/parallel_failure.h"
#include "tools/cli/plan_json.h"

namespace aerobatch::cli {

namespace {

// The shortest %.Pg text that reads back as the same double (what runs.jsonl holds). No P below
// the digit count of the shortest round-trip string (std::to_chars) can read back, so the search
// starts there: the same text as searching from P = 1, about 9x faster (a sweep's logs hold
// millions of these: 10 s of host time for 120,000 runs on the H100's machine before).
std::string real(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char shortest[32];
  const std::to_chars_result r =
      std::to_chars(shortest, shortest + sizeof shortest, v, std::chars_format::scientific);
  int digits = 0;
  for (const char* p = shortest; p < r.ptr && *p != 'e'; ++p) digits += *p >= '0' && *p <= '9';
  char buf[32];
  for (int precision = std::max(digits, 1); precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

// the same for a float parameter (1.1, not 1.100000023841858)
std::string real(float v) {
  char buf[32];
  for (int precision = 1; precision <= 9; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, double(v));
    if (std::strtof(buf, nullptr) == v) break;
  }
  return buf;
}

std::string integer(int64_t v) { return std::to_string(v); }

// OMPL's planner names are library_Planner; ours say whose they are
std::string planner_label(PlannerKind k) { return std::string("aerobatch_") + planner_name(k); }

constexpr int kStatusTimeout = 4, kStatusExact = 6;

// a run's properties, sorted by name as OMPL writes them
const char* const kRunProperties[] = {"distance queries INTEGER",
                                      "edge checks INTEGER",
                                      "first solution iteration INTEGER",
                                      "graph states INTEGER",
                                      "iterations INTEGER",
                                      "rewires INTEGER",
                                      "seed INTEGER",
                                      "solution length REAL",
                                      "solution segments INTEGER",
                                      "solved BOOLEAN",
                                      "status ENUM",
                                      "time REAL",
                                      "world INTEGER"};
const char* const kStatusEnum =
    "status|Unknown status|Invalid start|Invalid goal|Unrecognized goal type|Timeout|"
    "Approximate solution|Exact solution|Crash|Abort|Infeasible";

}  // namespace

std::string ompl_log_path(const SweepPlan& plan, const SweepMap& m) {
  std::string name = m.name;
  std::replace(name.begin(), name.end(), ':', '-');
  return plan.out + "/" + name + ".log";
}

void write_ompl_log(std::ostream& out, const SweepPlan& plan, size_t map, const RunRecords& records,
                    const OmplLogContext& ctx) {
  const SweepMap& m = plan.maps[map];
  std::vector<SweepCell> cells;
  for (const SweepCell& c : plan.cells())
    if (c.map == map) cells.push_back(c);

  // the experiment's totals over the runs present
  double total_s = 0.0, longest_s = 0.0;
  int64_t most_runs = 0;
  for (const SweepCell& c : cells) {
    int64_t n = 0;
    for (int64_t r = 0; r < c.runs; ++r) {
      auto it = records.find(plan.key_of(c, r));
      if (it == records.end()) continue;
      ++n;
      total_s += it->second.plan_ms / 1000.0;
      longest_s = std::max(longest_s, it->second.plan_ms / 1000.0);
    }
    most_runs = std::max(most_runs, n);
  }
  const double mb_per_run =
      double(plan_batch_bytes(1, plan.base, "--iters", plan.iters_text)) / (1024.0 * 1024.0);

  out << "aerobatch version " << AEROBATCH_VERSION_STRING << "\n";
  out << "Experiment " << m.name << "\n";
  const std::vector<std::pair<std::string, std::string>> exp_props = {
      {"iterations INTEGER", integer(plan.base.iterations)},
      {"margin REAL", real(plan.base.margin_m)},
      {"worlds INTEGER", integer(m.worlds)},
      {"first seed INTEGER", std::to_string(plan.seed_first)},
      {"seeds INTEGER", std::to_string(plan.seed_count())}};
  out << exp_props.size() << " experiment properties\n";
  for (const auto& p : exp_props) out << p.first << " = " << p.second << "\n";
  out << "Running on " << (ctx.host.empty() ? "UNKNOWN" : ctx.host) << "\n";
  out << "Starting at " << ctx.started_at << "\n";
  out << "<<<|\n" << ctx.setup << "|>>>\n";
  out << "<<<|\nbackend " << backend_name(plan.backend) << ", " << ctx.threads
      << " CPU threads per process\n|>>>\n";
  out << plan.seed_first << " is the random seed\n";
  out << real(longest_s) << " seconds per run\n";
  out << real(mb_per_run) << " MB per run\n";
  out << most_runs << " runs per planner\n";
  out << real(total_s) << " seconds spent to collect the data\n";
  out << "1 enum type\n" << kStatusEnum << "\n";
  out << cells.size() << " planners\n";

  for (const SweepCell& c : cells) {
    const PlannerParams p = params_for(c.planner, plan.base);
    out << planner_label(c.planner) << "\n";
    const std::vector<std::pair<std::string, std::string>> common = {
        {"gamma_scale", real(p.gamma_scale)},
        {"goal_bias", real(p.goal_bias)},
        {"goal_tolerance", real(p.goal_tolerance_m)},
        {"informed", integer(p.informed)},
        {"iterations", integer(p.iterations)},
        {"k_scale", real(p.k_scale)},
        {"margin", real(p.margin_m)},
        {"range", real(p.eta_m)},
        {"rewire", integer(p.rewire)},
        {"robot_radius", real(p.robot_radius_m)},
        {"use_k_nearest", integer(p.rewire && p.k_nearest)}};  // OMPL's RRTstar name
    out << common.size() << " common properties\n";
    for (const auto& kv : common) out << kv.first << " = " << kv.second << "\n";

    // the cell's runs present
    std::vector<const RunRecord*> runs;
    std::vector<int64_t> run_index;
    for (int64_t r = 0; r < c.runs; ++r) {
      auto it = records.find(plan.key_of(c, r));
      if (it == records.end()) continue;
      runs.push_back(&it->second);
      run_index.push_back(r);
    }
    // the rows and progress lines formatted on all the CPU's threads, a block of runs each (a
    // map of a 10,000-seed sweep holds 30,000 runs and millions of progress samples), written in
    // run order
    const int64_t n = int64_t(runs.size());
    const int64_t blocks = std::min<int64_t>(n, 4 * int64_t(omp_get_max_threads()));
    std::vector<std::string> row_text(static_cast<size_t>(blocks)),
        progress_text(static_cast<size_t>(blocks));
    ParallelFailure failure;  // a block's text may not fit in memory
#pragma omp parallel for schedule(dynamic, 1)
    for (int64_t b = 0; b < blocks; ++b)
      failure.guard(b, [&] {
        std::string& rows = row_text[size_t(b)];
        std::string& progress = progress_text[size_t(b)];
        for (int64_t i = n * b / blocks; i < n * (b + 1) / blocks; ++i) {
          const RunRecord& rec = *runs[size_t(i)];
          const int64_t r = run_index[size_t(i)];
          // the values in kRunProperties' order
          const std::string values[] = {
              integer(rec.distance_queries),
              integer(rec.edge_checks),
              rec.first_solution_iteration >= 0 ? integer(rec.first_solution_iteration) : "",
              integer(rec.nodes),
              integer(rec.iterations),
              integer(rec.rewires),
              std::to_string(plan.seed_of(r)),
              rec.success ? real(rec.cost) : "",
              rec.success ? integer(std::max<int64_t>(rec.path_points - 1, 0)) : "",
              rec.success ? "1" : "0",
              integer(rec.success ? kStatusExact : kStatusTimeout),
              real(rec.plan_ms / 1000.0),
              std::to_string(plan.world_of(r))};
          static_assert(std::size(values) == std::size(kRunProperties), "a value per property");
          for (const std::string& v : values) rows.append(v).append("; ");
          rows += '\n';
          const double per_iteration_s =
              rec.iterations > 0 ? rec.plan_ms / 1000.0 / double(rec.iterations) : 0.0;
          for (const auto& h : rec.history)
            progress.append(real(h.second))
                .append(",")
                .append(integer(h.first))
                .append(",")
                .append(real(per_iteration_s * double(h.first)))
                .append(",;");
          progress += '\n';
        }
      });
    failure.rethrow_if_failed();
    // OMPL writes no property names for a planner without runs
    out << (runs.empty() ? 0 : std::size(kRunProperties)) << " properties for each run\n";
    if (!runs.empty())
      for (const char* name : kRunProperties) out << name << "\n";
    out << runs.size() << " runs\n";
    for (const std::string& rows : row_text) out << rows;

    // progress: one sample per improvement of the best cost (OMPL writes none without runs)
    if (runs.empty()) {
      out << ".\n";
      continue;
    }
    out << "3 progress properties for each run\n"
        << "best cost REAL\niterations INTEGER\ntime REAL\n";
    out << runs.size() << " runs\n";
    for (const std::string& progress : progress_text) out << progress;
    out << ".\n";
  }
}

}  // namespace aerobatch::cli
