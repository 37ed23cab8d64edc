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

#include <chrono>
#include <cstdio>
#include <cstdlib>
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
#include "tools/cli/sweep_mpi.h"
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
         " --backend " + a.backend + " --near " + a.near + " --k-scale " + a.k_scale + "\n";
}

// The share of rank `rank` of `size` in a cell's list of runs to do: a contiguous slice, so that
// rank 0 writing the shares in rank order writes them in the single process's order.
std::vector<int64_t> share_of(const std::vector<int64_t>& todo, int rank, int size) {
  const size_t n = todo.size();
  const size_t lo = n * size_t(rank) / size_t(size), hi = n * size_t(rank + 1) / size_t(size);
  return std::vector<int64_t>(todo.begin() + int64_t(lo), todo.begin() + int64_t(hi));
}

// TEST ONLY: AEROBATCH_TEST_FAIL_RANK=K makes rank K fail once it has planned one cell (the
// second cell it is given throws; with AEROBATCH_TEST_FAIL_HARD=1 it exits at once instead, as a
// killed process would), so the tests can check that a failed rank is reported, that the other
// ranks' runs are kept, and that --resume completes the sweep. Unset, it does nothing.
void test_hook_fail_after_first_cell(int rank, int cells_done) {
  const char* r = std::getenv("AEROBATCH_TEST_FAIL_RANK");
  if (!r || std::atoi(r) != rank || cells_done < 1) return;
  const char* hard = std::getenv("AEROBATCH_TEST_FAIL_HARD");
  if (hard && std::string(hard) == "1") std::_Exit(3);
  throw std::runtime_error("AEROBATCH_TEST_FAIL_RANK: rank " + std::to_string(rank) +
                           " fails after its first cell (test hook)");
}

// Message of one rank's share of one cell to rank 0: "ok\n" and one run per line, or
// "failed\n" and what went wrong (the rank sends nothing after that).
std::string ok_message(const CellRuns& res) {
  std::string text = "ok\n";
  for (const std::string& line : res.lines) text += line + "\n";
  return text;
}

// The runs of a share as the report names them: seeds (named maps) or (world, seed) pairs.
std::string describe_share(const SweepPlan& plan, const SweepCell& c,
                           const std::vector<int64_t>& share) {
  const SweepMap& m = plan.maps[c.map];
  std::string what = m.name + " x " + planner_name(c.planner) + ", ";
  if (share.empty()) return what + "no runs";
  auto run = [&](int64_t r) {
    return m.is_family ? "world " + std::to_string(plan.world_of(r)) + " seed " +
                             std::to_string(plan.seed_of(r))
                       : "seed " + std::to_string(plan.seed_of(r));
  };
  return what + std::to_string(share.size()) + " runs, " + run(share.front()) + " .. " +
         run(share.back());
}

struct RankFailure {
  int rank = 0;
  std::string where, what;
  int64_t runs_lost = 0;  // runs of its shares from the failed cell on
};

// What every rank needs to plan its shares: the config text (read by rank 0 only) and the runs
// to do per cell (rank 0 read runs.jsonl), as ranges of run indices.
std::string job_message(const std::string& config_text,
                        const std::vector<std::vector<int64_t>>& todo) {
  nlohmann::json j;
  j["ok"] = true;
  j["config"] = config_text;
  nlohmann::json cells = nlohmann::json::array();
  for (const std::vector<int64_t>& t : todo) {
    nlohmann::json ranges = nlohmann::json::array();
    for (size_t i = 0; i < t.size();) {
      size_t k = i + 1;
      while (k < t.size() && t[k] == t[k - 1] + 1) ++k;
      ranges.push_back({t[i], t[k - 1] + 1});
      i = k;
    }
    cells.push_back(ranges);
  }
  j["todo"] = cells;
  return j.dump();
}

std::vector<std::vector<int64_t>> todo_of_job(const nlohmann::json& job) {
  std::vector<std::vector<int64_t>> todo;
  for (const auto& ranges : job.at("todo")) {
    todo.emplace_back();
    for (const auto& r : ranges)
      for (int64_t k = r.at(0).get<int64_t>(); k < r.at(1).get<int64_t>(); ++k)
        todo.back().push_back(k);
  }
  return todo;
}

// Ranks other than 0: plan the shares rank 0 assigns and send the records (or the failure).
void run_worker(SweepArgs a, const SweepRanks& ranks) {
  std::string job_text;
  ranks.broadcast(job_text);
  const nlohmann::json job = nlohmann::json::parse(job_text);
  if (!job.at("ok").get<bool>()) return;  // rank 0 reports the bad input
  std::unique_ptr<SweepPlan> plan;
  std::string failure;
  try {
    if (!a.config.empty()) apply_sweep_config(a, job.at("config").get<std::string>(), a.config);
    plan = std::make_unique<SweepPlan>(make_sweep_plan(a, ranks.size()));
  } catch (const std::exception& e) {
    failure = e.what();
  }
  const std::vector<std::vector<int64_t>> todo = todo_of_job(job);
  std::vector<std::vector<int64_t>> shares;
  for (const std::vector<int64_t>& t : todo)
    shares.push_back(share_of(t, ranks.rank(), ranks.size()));
  std::unique_ptr<SweepRunPlanner> planner;
  if (plan) planner = std::make_unique<SweepRunPlanner>(*plan, shares);
  int cells_done = 0;
  bool failed = false;
  for (size_t c = 0; c < todo.size() && !failed; ++c) {
    if (todo[c].empty()) continue;
    std::string message;
    try {
      if (!failure.empty()) throw std::runtime_error(failure);
      test_hook_fail_after_first_cell(ranks.rank(), cells_done);
      message = ok_message(planner->cell(c));
    } catch (const std::exception& e) {
      message = std::string("failed\n") + e.what();
      failed = true;
    }
    ranks.send(0, message);
    ++cells_done;
  }
}

void run_root(SweepArgs a, const SweepRanks& ranks) {
  const bool many = ranks.size() > 1;
  std::string config_text;
  std::unique_ptr<SweepPlan> plan_ptr;
  RunRecords records;
  std::vector<std::vector<int64_t>> todo;
  try {
    if (!a.config.empty()) {
      config_text = read_config(a.config);
      apply_sweep_config(a, config_text, a.config);
    }
    plan_ptr = std::make_unique<SweepPlan>(make_sweep_plan(a, ranks.size()));
    const SweepPlan& p = *plan_ptr;
    std::error_code ec;
    std::filesystem::create_directories(p.out, ec);
    if (ec || !std::filesystem::is_directory(p.out))
      throw InputError("--out", aerobatch::quoted(p.out), "a folder that exists or can be created");
    check_writable_output("--out", p.out + "/summary.json");
    // what is done already
    if (std::filesystem::exists(p.out + "/runs.jsonl")) {
      if (!p.resume)
        throw InputError("--out", aerobatch::quoted(p.out),
                         "a folder without runs.jsonl, or --resume to continue it");
      const uint64_t complete = read_runs(p.out + "/runs.jsonl", p, records);
      // drop a line cut short, so that the runs appended next start on a line of their own
      if (complete < std::filesystem::file_size(p.out + "/runs.jsonl"))
        std::filesystem::resize_file(p.out + "/runs.jsonl", complete);
    }
    const std::vector<SweepCell> all = p.cells();
    todo.resize(all.size());
    for (size_t c = 0; c < all.size(); ++c)
      for (int64_t r = 0; r < all[c].runs; ++r)
        if (!records.count(p.key_of(all[c], r))) todo[c].push_back(r);
  } catch (...) {
    // the other ranks wait for the job: tell them there is none (rank 0 reports why)
    std::string none = R"({"ok": false})";
    ranks.broadcast(none);
    throw;
  }
  std::string job = job_message(config_text, todo);
  ranks.broadcast(job);

  const SweepPlan& plan = *plan_ptr;
  const std::string runs_path = plan.out + "/runs.jsonl";
  const std::string summary_path = plan.out + "/summary.json";
  const std::vector<SweepCell> cells = plan.cells();
  int64_t todo_cells = 0, todo_runs = 0;
  for (const std::vector<int64_t>& t : todo) {
    todo_cells += !t.empty();
    todo_runs += int64_t(t.size());
  }
  const std::string started_at = now_iso8601();
  SweepTotals totals;
  totals.threads = plan.backend == Backend::kCpu ? omp_get_max_threads() : 0;
  std::vector<RankFailure> failures;
  std::vector<bool> dead(size_t(ranks.size()), false);
  // the reports, all committed together at the end. A map's OMPL log is written once its last
  // cell is stored, so that on the cuda backend it is formatted while the next map plans.
  AtomicFileSet files;
  const OmplLogContext ctx{host_name(), started_at, setup_text(a), totals.threads};
  std::vector<bool> log_written(plan.maps.size(), false);
  // one map at a time: write_ompl_log formats a map's runs on all the CPU's threads (a thread per
  // map used 4 of the GPU machine's 16)
  const auto write_log = [&](size_t m) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::string path = ompl_log_path(plan, plan.maps[m]);
    std::ofstream f(files.temp_path_for(path));
    write_ompl_log(f, plan, m, records, ctx);
    if (!f) throw std::runtime_error("cannot write " + path);
    log_written[m] = true;
    timeline(("sweep: OMPL log of " + plan.maps[m].name).c_str());
    totals.ompl_logs_ms_now +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  {
    std::ofstream runs(runs_path, std::ios::app);
    if (!runs) throw std::runtime_error("cannot open " + runs_path + " for appending");
    std::vector<std::vector<int64_t>> shares0;
    for (const std::vector<int64_t>& t : todo) shares0.push_back(share_of(t, 0, ranks.size()));
    SweepRunPlanner planner(plan, shares0);
    SweepProgress progress(progress_wanted(plan.progress, plan.quiet), todo_cells, todo_runs);
    int cells_done = 0;
    double cell_calls_ms = 0.0;  // rank 0's time in planner.cell
    totals.setup_ms_now = program_elapsed_ms();
    timeline("sweep: first batch");
    for (size_t c = 0; c < cells.size(); ++c) {
      if (todo[c].empty()) continue;
      const auto t0 = std::chrono::steady_clock::now();
      double batch_ms = 0.0;
      int64_t planned = 0;
      // rank 0's share, then each other rank's, in rank order
      for (int r = 0; r < ranks.size(); ++r) {
        const std::vector<int64_t> share = share_of(todo[c], r, ranks.size());
        if (dead[size_t(r)]) {
          for (RankFailure& f : failures)
            if (f.rank == r) f.runs_lost += int64_t(share.size());
          continue;
        }
        std::vector<std::string> lines;
        std::vector<std::pair<RunKey, RunRecord>> parsed;  // rank 0's own: from its objects
        std::string error;
        if (r == 0) {
          try {
            test_hook_fail_after_first_cell(0, cells_done);
            const auto b0 = std::chrono::steady_clock::now();
            CellRuns res = planner.cell(c);
            cell_calls_ms +=
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - b0)
                    .count();
            batch_ms = res.wall_ms;
            lines = std::move(res.lines);
            parsed = std::move(res.records);
          } catch (const std::exception& e) {
            error = e.what();
          }
        } else {
          const std::string msg = ranks.receive(r);
          const size_t eol = msg.find('\n');
          if (msg.compare(0, eol, "ok") != 0) {
            error = eol == std::string::npos ? msg : msg.substr(eol + 1);
          } else {
            for (size_t pos = eol + 1; pos < msg.size();) {
              const size_t e = msg.find('\n', pos);
              lines.push_back(msg.substr(pos, e - pos));
              pos = e + 1;
            }
          }
        }
        if (!error.empty()) {
          dead[size_t(r)] = true;
          failures.push_back(
              {r, describe_share(plan, cells[c], share), error, int64_t(share.size())});
          continue;
        }
        try {
          const auto s0 = std::chrono::steady_clock::now();
          if (r != 0) parsed = records_of_lines(lines);
          for (size_t i = 0; i < lines.size(); ++i) {
            runs << lines[i] << "\n";
            records[parsed[i].first] = std::move(parsed[i].second);
          }
          totals.storing_ms_now +=
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - s0)
                  .count();
        } catch (const std::exception& e) {
          if (!many) throw;
          std::fprintf(stderr, "error: rank 0 cannot store the runs of rank %d: %s\n", r, e.what());
          ranks.abort(1);
        }
        planned += int64_t(lines.size());
      }
      runs.flush();
      if (!runs) {
        if (many) {
          std::fprintf(stderr, "error: cannot write %s\n", runs_path.c_str());
          ranks.abort(1);
        }
        throw std::runtime_error("cannot write " + runs_path);
      }
      ++cells_done;
      // one process: the batch's planning time; several: the cell's wall time on rank 0
      const double cell_ms =
          many ? std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                     .count()
               : batch_ms;
      totals.planned_now += planned;
      totals.planning_ms_now += cell_ms;
      if (!plan.quiet) {
        progress.clear();
        std::printf("  %-13s %-8s %lld runs in %.1f ms\n", plan.maps[cells[c].map].name.c_str(),
                    planner_name(cells[c].planner), static_cast<long long>(planned), cell_ms);
        std::fflush(stdout);
      }
      progress.cell_done(int64_t(todo[c].size()));
      timeline(
          ("sweep: stored " + plan.maps[cells[c].map].name + " " + planner_name(cells[c].planner))
              .c_str());
      bool map_done = true;
      for (size_t k = c + 1; k < cells.size() && map_done; ++k)
        map_done = cells[k].map != cells[c].map || todo[k].empty();
      if (map_done) {
        try {
          write_log(cells[c].map);
        } catch (const std::exception& e) {
          if (!many) throw;
          std::fprintf(stderr, "error: %s\n", e.what());  // the other ranks are still sending
          ranks.abort(1);
        }
      }
    }
    progress.finish();
    totals.batch_host_ms_now = cell_calls_ms - planner.planning_ms();
    totals.batch_before_ms_now = planner.batch_before_ms();
    totals.batch_after_ms_now = planner.batch_after_ms();
    totals.batch_release_ms_now = planner.batch_release_ms();
    totals.waiting_ms_now = planner.waiting_ms();
    totals.records_ms_now = planner.records_ms();
  }

  // the logs of the maps that had nothing left to plan (--resume), then the summary, so that it
  // can say their time
  const auto reports_start = std::chrono::steady_clock::now();
  for (size_t m = 0; m < plan.maps.size(); ++m)
    if (!log_written[m]) write_log(m);
  totals.to_summary_ms_now = program_elapsed_ms();
  timeline("sweep: summary");
  const nlohmann::json summary =
      sweep_summary(plan, records, totals, plan.quiet ? nullptr : stdout);
  {
    std::ofstream f(files.temp_path_for(summary_path));
    f << summary.dump(2) << "\n";
    if (!f) throw std::runtime_error("cannot write " + summary_path);
  }
  files.commit();
  timeline("sweep: files committed");
  if (!plan.quiet) {
    std::printf("\n%lld runs planned now in %.1f ms on %s%s; wrote %s, %s and %zu OMPL logs\n",
                static_cast<long long>(totals.planned_now), totals.planning_ms_now,
                backend_name(plan.backend),
                many ? (" x " + std::to_string(ranks.size()) + " ranks").c_str() : "",
                runs_path.c_str(), summary_path.c_str(), plan.maps.size());
    std::printf(
        "host time on rank 0: %.1f ms before the first batch, %.1f ms around the planning "
        "(worlds, buffers, copies, records), %.1f ms storing the runs, %.1f ms writing the "
        "reports\n",
        totals.setup_ms_now, totals.batch_host_ms_now, totals.storing_ms_now,
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - reports_start)
            .count());
  }
  if (!failures.empty()) {
    int64_t lost = 0;
    std::string what;
    for (const RankFailure& f : failures) {
      lost += f.runs_lost;
      what += (what.empty() ? "" : "; ") + std::string("rank ") + std::to_string(f.rank) +
              " failed at " + f.where + " (" + f.what + "), " + std::to_string(f.runs_lost) +
              " of its runs missing";
    }
    throw std::runtime_error(what + "; the other runs are in " + runs_path + "; run the same " +
                             "command with --resume to plan the " + std::to_string(lost) +
                             " missing runs");
  }
}

void run_sweep(const SweepArgs& a) {
  bool worker = false;
  {
    SweepRanks ranks;
    if (ranks.mpi()) ranks.select_local_device();
    worker = ranks.rank() != 0;
    if (worker)
      run_worker(a, ranks);
    else
      run_root(a, ranks);
  }
  // A rank other than 0 exits 0 even when its share failed: rank 0 reports every rank's failure
  // and its exit status is the job's. (A rank exiting non-zero makes mpirun kill the job, rank 0
  // included, before rank 0 could write the report.)
  if (worker) std::exit(0);
}

}  // namespace

void add_sweep_command(CLI::App& app) {
  auto args = std::make_shared<SweepArgs>();
  CLI::App* cmd = app.add_subcommand(
      "sweep",
      "plan maps x planners x seeds (each cell one batch); table, runs.jsonl, summary.json and "
      "OMPL benchmark logs. Under mpirun (an MPI build) the ranks share every cell and rank 0 "
      "writes the same files");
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
  opt("near", args->near,
      "near set of rrtstar and informed: ball (the r(n) radius, default) or k-nearest (the k(n) "
      "nearest nodes); rrt ignores it");
  opt("k_scale", args->k_scale,
      "s in k(n) = ceil(s e (1 + 1/3) log n) with --near k-nearest, > 1 (default 1.1)");
  cmd->add_option("--config", args->config,
                  "JSON object with any of the fields maps, planners, seeds, iters, margin, "
                  "world_seed, backend, out, near, k_scale (lists or strings); a flag given too "
                  "overrides it");
  cmd->add_option("--batch", args->batch,
                  "cell: a batch per map x planner; map: a named map's planners in one batch "
                  "(fills a GPU; plan_ms is then the map batch's time per run); auto (default): "
                  "map on the cuda backend, cell on the cpu");
  cmd->add_option("--overlap", args->overlap,
                  "with --batch map: plan the next named map on a second thread while this "
                  "one's records are built: on, off, or auto (default: on the cuda backend)");
  cmd->add_flag("--resume", args->resume, "skip the runs already in DIR/runs.jsonl");
  cmd->add_flag("--quiet", args->quiet, "print nothing on success (no progress bar)");
  cmd->add_flag("--progress", args->progress,
                "progress bar on stderr even when stderr is not a terminal");
  cmd->callback([args] { run_sweep(*args); });
}

}  // namespace aerobatch::cli
