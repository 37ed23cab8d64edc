// aerobatch sweep: maps x planners x seeds in one run. The runs of a (map, planner) cell that are
// not done yet are planned together as one batch through the batched planner; each run is appended
// to DIR/runs.jsonl (flushed after each cell, so --resume can skip what is done), the table and the
// paired comparisons are printed, and DIR/summary.json and the OMPL benchmark logs DIR/<map>.log
// are written (atomically, from every record in runs.jsonl) at the end.
//
// sweep_plan.h says what the runs of a cell are; sweep_report.h the statistics; ompl_log.h the
// benchmark log. plan_ms of a run is its batch's wall time divided by the batch size (the envs of
// a batch run concurrently: an amortised time per plan, not a single plan's latency).
#include <unistd.h>

#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include <omp.h>
#include "host/atomic_file.h"
#include "host/error.h"
#include "tools/cli/commands.h"
#include "tools/cli/ompl_log.h"
#include "tools/cli/sweep_exec.h"
#include "tools/cli/sweep_plan.h"
#include "tools/cli/sweep_progress.h"
#include "tools/cli/sweep_records.h"
#include "tools/cli/sweep_report.h"

namespace aerobatch::cli {

namespace {

std::string read_config(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in || std::filesystem::is_directory(path))
    throw InputError("--config", aerobatch::quoted(path), "a readable JSON file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string now_iso8601() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

std::string host_name() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "";
  return buf;
}

std::string setup_text(const SweepArgs& a) {
  return "aerobatch sweep --maps " + a.maps + " --planners " + a.planners + " --seeds " + a.seeds +
         " --iters " + a.iters + " --margin " + a.margin + " --world-seed " + a.world_seed +
         " --backend " + a.backend + "\n";
}

void run_sweep(SweepArgs a) {
  if (!a.config.empty()) apply_sweep_config(a, read_config(a.config), a.config);
  const SweepPlan plan = make_sweep_plan(a);
  std::error_code ec;
  std::filesystem::create_directories(plan.out, ec);
  if (ec || !std::filesystem::is_directory(plan.out))
    throw InputError("--out", aerobatch::quoted(plan.out),
                     "a folder that exists or can be created");
  const std::string runs_path = plan.out + "/runs.jsonl";
  const std::string summary_path = plan.out + "/summary.json";
  check_writable_output("--out", summary_path);

  // what is done already
  RunRecords records;
  if (std::filesystem::exists(runs_path)) {
    if (!plan.resume)
      throw InputError("--out", aerobatch::quoted(plan.out),
                       "a folder without runs.jsonl, or --resume to continue it");
    read_runs(runs_path, plan, records);
  }
  std::ofstream runs(runs_path, std::ios::app);
  if (!runs) throw std::runtime_error("cannot open " + runs_path + " for appending");

  const std::vector<SweepCell> cells = plan.cells();
  std::vector<std::vector<int64_t>> todo(cells.size());
  int64_t todo_cells = 0, todo_runs = 0;
  for (size_t c = 0; c < cells.size(); ++c) {
    for (int64_t r = 0; r < cells[c].runs; ++r)
      if (!records.count(plan.key_of(cells[c], r))) todo[c].push_back(r);
    todo_cells += !todo[c].empty();
    todo_runs += int64_t(todo[c].size());
  }

  const std::string started_at = now_iso8601();
  SweepTotals totals;
  totals.threads = plan.backend == Backend::kCpu ? omp_get_max_threads() : 0;
  SweepWorlds worlds(plan);
  SweepProgress progress(progress_wanted(plan.progress, plan.quiet), todo_cells, todo_runs);
  for (size_t c = 0; c < cells.size(); ++c) {
    if (todo[c].empty()) continue;
    const CellRuns res = plan_cell_runs(plan, cells[c], todo[c], worlds);
    for (const nlohmann::json& j : res.runs) {
      runs << j.dump() << "\n";
      records[key_of_record(j)] = record_of(j);
    }
    runs.flush();
    if (!runs) throw std::runtime_error("cannot write " + runs_path);
    totals.planned_now += int64_t(todo[c].size());
    totals.planning_ms_now += res.wall_ms;
    if (!plan.quiet) {
      progress.clear();
      std::printf("  %-13s %-8s %zu runs in %.1f ms\n", plan.maps[cells[c].map].name.c_str(),
                  planner_name(cells[c].planner), todo[c].size(), res.wall_ms);
      std::fflush(stdout);
    }
    progress.cell_done(int64_t(todo[c].size()));
  }
  progress.finish();

  // the reports, from every record
  const nlohmann::json summary =
      sweep_summary(plan, records, totals, plan.quiet ? nullptr : stdout);
  AtomicFileSet files;
  {
    std::ofstream f(files.temp_path_for(summary_path));
    f << summary.dump(2) << "\n";
    if (!f) throw std::runtime_error("cannot write " + summary_path);
  }
  const OmplLogContext ctx{host_name(), started_at, setup_text(a), totals.threads};
  for (size_t m = 0; m < plan.maps.size(); ++m) {
    const std::string path = ompl_log_path(plan, plan.maps[m]);
    std::ofstream f(files.temp_path_for(path));
    write_ompl_log(f, plan, m, records, ctx);
    if (!f) throw std::runtime_error("cannot write " + path);
  }
  files.commit();
  if (!plan.quiet)
    std::printf("\n%lld runs planned now in %.1f ms on %s; wrote %s, %s and %zu OMPL logs\n",
                static_cast<long long>(totals.planned_now), totals.planning_ms_now,
                backend_name(plan.backend), runs_path.c_str(), summary_path.c_str(),
                plan.maps.size());
}

}  // namespace

void add_sweep_command(CLI::App& app) {
  auto args = std::make_shared<SweepArgs>();
  CLI::App* cmd = app.add_subcommand(
      "sweep",
      "plan maps x planners x seeds (each cell one batch); table, runs.jsonl, summary.json and "
      "OMPL benchmark logs");
  // remembers which fields the command line gave, so that they override --config
  auto opt = [&](const std::string& key, std::string& field, const std::string& help) {
    std::string flag = "--" + key;
    for (char& ch : flag)
      if (ch == '_') ch = '-';
    cmd->add_option(flag, field, help)->each([args, key](const std::string&) {
      args->given.insert(key);
    });
  };
  opt("maps", args->maps,
      "comma list of named maps (empty, forest_sparse, forest_dense, window) and family maps "
      "FAMILY:N (empty, forest, window, boxes, maze; worlds 0..N-1, every world planned with "
      "every seed)");
  opt("planners", args->planners, "comma list of rrt, rrtstar, informed");
  opt("seeds", args->seeds,
      "FIRST:END, planner seeds FIRST..END-1 (default 1000:1040); for a family map each world "
      "is planned with each seed");
  opt("iters", args->iters, "iterations per run (default 4000)");
  opt("margin", args->margin, "clearance margin over the robot radius, m (default 0)");
  opt("world_seed", args->world_seed, "family seed of the worlds of family maps (default 0)");
  opt("backend", args->backend, "auto, cpu or cuda (default auto)");
  opt("out", args->out, "output folder (runs.jsonl, summary.json, <map>.log)");
  cmd->add_option("--config", args->config,
                  "JSON object with any of the fields maps, planners, seeds, iters, margin, "
                  "world_seed, backend, out (lists or strings); a flag given too overrides it");
  cmd->add_flag("--resume", args->resume, "skip the runs already in DIR/runs.jsonl");
  cmd->add_flag("--quiet", args->quiet, "print nothing on success (no progress bar)");
  cmd->add_flag("--progress", args->progress,
                "progress bar on stderr even when stderr is not a terminal");
  cmd->callback([args] { run_sweep(*args); });
}

}  // namespace aerobatch::cli
