// aerobatch sweep: maps x planners x seeds in one run. All seeds of a (map, planner) cell are
// planned together as one batch through the batched planner; each run is appended to
// DIR/runs.jsonl (flushed after each cell, so --resume can skip what is done), the table and the
// paired comparisons are printed and DIR/summary.json is written (atomically) at the end.
//
// Statistics: cost mean +- 95 % CI (t quantile, planners/stats.h) over the successful runs of a
// cell; paired differences over the seeds where both planners succeeded. plan_ms of a run is its
// batch's wall time divided by the batch size (the envs of a batch run concurrently: an amortised
// time per plan, not a single plan's latency).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include <omp.h>
#include "envs/maps/named_maps.h"
#include "host/atomic_file.h"
#include "host/error.h"
#include "host/memory.h"
#include "planners/rrt.h"
#include "planners/stats.h"
#include "tools/cli/args.h"
#include "tools/cli/commands.h"
#include "tools/cli/plan_json.h"

namespace aerobatch::cli {

namespace {

struct SweepArgs {
  std::string maps = "empty,forest_sparse,forest_dense,window", planners = "rrt,rrtstar,informed",
              seeds = "1000:1040", iters = "4000", margin = "0", backend = "auto", out;
  bool resume = false, quiet = false;
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t c = s.find(',', start);
    out.push_back(s.substr(start, c == std::string::npos ? std::string::npos : c - start));
    if (c == std::string::npos) break;
    start = c + 1;
  }
  return out;
}

struct Record {
  bool success = false;
  double cost = 0.0, plan_ms = 0.0, nodes = 0.0, edge_checks = 0.0;
};

using Key = std::tuple<std::string, std::string, uint64_t>;  // map, planner, seed

Record record_of(const nlohmann::json& j) {
  Record r;
  r.success = j.at("success").get<bool>();
  r.cost = r.success ? j.at("cost").get<double>() : 0.0;
  r.plan_ms = j.at("plan_ms").get<double>();
  r.nodes = j.at("nodes").get<double>();
  r.edge_checks = j.at("edge_checks").get<double>();
  return r;
}

void run_sweep(const SweepArgs& a) {
  std::vector<NamedMap> maps;
  for (const std::string& m : split(a.maps)) maps.push_back(parse_named_map(m, "--maps"));
  std::vector<PlannerKind> kinds;
  for (const std::string& p : split(a.planners)) kinds.push_back(parse_planner(p, "--planners"));
  const size_t colon = a.seeds.find(':');
  if (colon == std::string::npos)
    throw InputError("--seeds", quoted(a.seeds), "FIRST:END (seeds FIRST..END-1, FIRST < END)");
  const uint64_t s0 = parse_uint64("--seeds", a.seeds.substr(0, colon));
  const uint64_t s1 = parse_uint64("--seeds", a.seeds.substr(colon + 1));
  if (!(s0 < s1) || s1 - s0 > 1000000)
    throw InputError("--seeds", quoted(a.seeds),
                     "FIRST:END with FIRST < END and at most 1000000 seeds");
  PlannerParams base;
  base.iterations = int32_t(parse_int("--iters", a.iters, 1, 1000000));
  base.margin_m = parse_nonnegative_float("--margin", a.margin);
  const Backend backend = parse_backend(a.backend);
  // each cell is one batch of all seeds: refuse before any output exists
  const std::string request = "--seeds " + a.seeds + " --iters " + a.iters;
  require_memory(backend, plan_batch_bytes(int64_t(s1 - s0), base, "--seeds", request), "--seeds",
                 request);
  if (a.out.empty()) throw InputError("--out", quoted(a.out), "a folder path");
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec || !std::filesystem::is_directory(a.out))
    throw InputError("--out", quoted(a.out), "a folder that exists or can be created");
  const std::string runs_path = a.out + "/runs.jsonl";
  const std::string summary_path = a.out + "/summary.json";
  check_writable_output("--out", summary_path);

  // what is done already
  std::map<Key, Record> records;
  if (std::filesystem::exists(runs_path)) {
    if (!a.resume)
      throw InputError("--out", quoted(a.out),
                       "a folder without runs.jsonl, or --resume to continue it");
    std::ifstream in(runs_path);
    std::string line;
    int64_t line_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      if (line.empty()) continue;
      nlohmann::json j;
      try {
        j = nlohmann::json::parse(line);
        if (j.at("iters").get<int64_t>() != base.iterations)
          throw InputError("--iters", a.iters,
                           "the budget of the runs in " + runs_path + " (" +
                               std::to_string(j.at("iters").get<int64_t>()) + ")");
        records[Key{j.at("map").get<std::string>(), j.at("planner").get<std::string>(),
                    j.at("seed").get<uint64_t>()}] = record_of(j);
      } catch (const nlohmann::json::exception&) {
        throw InputError(runs_path, "line " + std::to_string(line_no),
                         "one JSON run object per line (as written by aerobatch sweep)");
      }
    }
  }
  std::ofstream runs(runs_path, std::ios::app);
  if (!runs) throw std::runtime_error("cannot open " + runs_path + " for appending");

  int64_t planned = 0;
  double total_ms = 0.0;
  for (NamedMap m : maps) {
    const std::string mname = named_map_name(m);
    std::unique_ptr<MapWorld> world;
    for (PlannerKind k : kinds) {
      const std::string pname = planner_name(k);
      std::vector<uint64_t> todo;
      for (uint64_t s = s0; s < s1; ++s)
        if (!records.count(Key{mname, pname, s})) todo.push_back(s);
      if (todo.empty()) continue;
      if (!world) world = std::make_unique<MapWorld>(build_named_map(backend, m));
      std::vector<PlanProblem> problems;
      for (uint64_t s : todo) problems.push_back(problem_for_map(*world, s));
      const PlanBatchResult res = plan_batch(backend, world->view(), problems, params_for(k, base));
      const double per_plan = res.wall_ms / double(todo.size());
      for (size_t i = 0; i < todo.size(); ++i) {
        const nlohmann::json j =
            run_json(mname, pname, todo[i], base.iterations, res.runs[i], per_plan);
        runs << j.dump() << "\n";
        records[Key{mname, pname, todo[i]}] = record_of(j);
      }
      runs.flush();
      if (!runs) throw std::runtime_error("cannot write " + runs_path);
      planned += int64_t(todo.size());
      total_ms += res.wall_ms;
      if (!a.quiet)
        std::printf("  %-13s %-8s %zu runs in %.1f ms\n", mname.c_str(), pname.c_str(), todo.size(),
                    res.wall_ms);
    }
  }

  // the table
  nlohmann::json summary;
  summary["backend"] = backend_name(backend);
  summary["threads"] = backend == Backend::kCpu ? omp_get_max_threads() : 0;
  summary["iters"] = base.iterations;
  summary["margin_m"] = double(base.margin_m);
  summary["seeds"] = {s0, s1};
  summary["planned_now"] = planned;
  summary["planning_ms_now"] = total_ms;
  nlohmann::json cells = nlohmann::json::array(), pairs = nlohmann::json::array();
  auto costs = [&](const std::string& mn, const std::string& pn) {
    std::map<uint64_t, double> c;
    for (uint64_t s = s0; s < s1; ++s) {
      auto it = records.find(Key{mn, pn, s});
      if (it != records.end() && it->second.success) c[s] = it->second.cost;
    }
    return c;
  };
  if (!a.quiet)
    std::printf("\n%-14s %-9s %-16s %8s %10s %9s %12s\n", "map", "planner", "cost (m) +- 95%",
                "success", "ms/plan", "nodes", "edge checks");
  for (NamedMap m : maps) {
    const std::string mn = named_map_name(m);
    for (PlannerKind k : kinds) {
      const std::string pn = planner_name(k);
      std::vector<double> c, ms, nodes, checks;
      int64_t n = 0, ok = 0;
      for (uint64_t s = s0; s < s1; ++s) {
        auto it = records.find(Key{mn, pn, s});
        if (it == records.end()) continue;
        ++n;
        ms.push_back(it->second.plan_ms);
        nodes.push_back(it->second.nodes);
        checks.push_back(it->second.edge_checks);
        if (it->second.success) {
          ++ok;
          c.push_back(it->second.cost);
        }
      }
      const MeanCi mc = mean_ci(c);
      const double rate = n ? double(ok) / double(n) : 0.0;
      nlohmann::json cell = {{"map", mn},
                             {"planner", pn},
                             {"runs", n},
                             {"success_rate", rate},
                             {"cost_mean", mc.mean},
                             {"cost_ci95", mc.half_width},
                             {"cost_sd", mc.sd},
                             {"plan_ms_mean", mean_ci(ms).mean},
                             {"nodes_mean", mean_ci(nodes).mean},
                             {"edge_checks_mean", mean_ci(checks).mean}};
      cells.push_back(cell);
      if (!a.quiet)
        std::printf("%-14s %-9s %7.2f +- %-5.2f %7.1f%% %10.2f %9.0f %12.0f\n", mn.c_str(),
                    pn.c_str(), mc.mean, mc.half_width, 100.0 * rate, mean_ci(ms).mean,
                    mean_ci(nodes).mean, mean_ci(checks).mean);
    }
  }
  const std::vector<std::pair<PlannerKind, PlannerKind>> comparisons = {
      {PlannerKind::kRrt, PlannerKind::kRrtStar}, {PlannerKind::kRrtStar, PlannerKind::kInformed}};
  bool header = false;
  for (NamedMap m : maps) {
    const std::string mn = named_map_name(m);
    for (const auto& cmp : comparisons) {
      bool have_a = false, have_b = false;
      for (PlannerKind k : kinds) {
        have_a = have_a || k == cmp.first;
        have_b = have_b || k == cmp.second;
      }
      if (!have_a || !have_b) continue;
      const auto ca = costs(mn, planner_name(cmp.first)), cb = costs(mn, planner_name(cmp.second));
      std::vector<double> va, vb;
      for (const auto& kv : ca) {
        auto it = cb.find(kv.first);
        if (it == cb.end()) continue;
        va.push_back(kv.second);
        vb.push_back(it->second);
      }
      const PairedDiff pd = paired_diff(va, vb);
      const std::string label =
          std::string(planner_name(cmp.first)) + " - " + planner_name(cmp.second);
      pairs.push_back({{"map", mn},
                       {"comparison", label},
                       {"pairs", pd.diff.n},
                       {"mean_diff", pd.diff.mean},
                       {"ci95", pd.diff.half_width},
                       {"t", pd.t}});
      if (!a.quiet) {
        if (!header) std::printf("\npaired on the same seeds (both solved):\n");
        header = true;
        std::printf("%-14s %-19s %+7.2f +- %-5.2f (t = %.1f, %lld pairs)\n", mn.c_str(),
                    label.c_str(), pd.diff.mean, pd.diff.half_width, pd.t,
                    static_cast<long long>(pd.diff.n));
      }
    }
  }
  summary["cells"] = cells;
  summary["paired"] = pairs;
  AtomicFileSet files;
  {
    std::ofstream f(files.temp_path_for(summary_path));
    f << summary.dump(2) << "\n";
    if (!f) throw std::runtime_error("cannot write " + summary_path);
  }
  files.commit();
  if (!a.quiet)
    std::printf("\n%lld runs planned now in %.1f ms on %s; wrote %s and %s\n",
                static_cast<long long>(planned), total_ms, backend_name(backend), runs_path.c_str(),
                summary_path.c_str());
}

}  // namespace

void add_sweep_command(CLI::App& app) {
  auto args = std::make_shared<SweepArgs>();
  CLI::App* cmd = app.add_subcommand(
      "sweep", "plan maps x planners x seeds (each cell one batch); table, runs.jsonl, summary");
  cmd->add_option("--maps", args->maps, "comma list of empty, forest_sparse, forest_dense, window");
  cmd->add_option("--planners", args->planners, "comma list of rrt, rrtstar, informed");
  cmd->add_option("--seeds", args->seeds, "FIRST:END, seeds FIRST..END-1 (default 1000:1040)");
  cmd->add_option("--iters", args->iters, "iterations per run (default 4000)");
  cmd->add_option("--margin", args->margin,
                  "clearance margin over the robot radius, m (default 0)");
  cmd->add_option("--backend", args->backend, "auto, cpu or cuda (default auto)");
  cmd->add_option("--out", args->out, "output folder (runs.jsonl, summary.json)")->required();
  cmd->add_flag("--resume", args->resume, "skip the runs already in DIR/runs.jsonl");
  cmd->add_flag("--quiet", args->quiet, "print nothing on success");
  cmd->callback([args] { run_sweep(*args); });
}

}  // namespace aerobatch::cli
