// aerobatch plan: one planner run on one named map; prints the path and writes it as JSON, and
// with --events the run's event log (README, "Event logs").
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "envs/maps/named_maps.h"
#include "host/atomic_file.h"
#include "host/error.h"
#include "planners/rrt.h"
#include "tools/cli/args.h"
#include "tools/cli/commands.h"
#include "tools/cli/plan_json.h"

namespace aerobatch::cli {

namespace {

struct PlanArgs {
  std::string map, planner, seed, iters = "4000", margin = "0", backend = "auto", out;
  std::string k_scale = "1.1", events, events_capacity = "0";
  bool k_nearest = false, quiet = false;
};

void run_plan(const PlanArgs& a) {
  const NamedMap map = parse_named_map(a.map, "--map");
  const PlannerKind kind = parse_planner(a.planner, "--planner");
  const uint64_t seed = parse_uint64("--seed", a.seed);
  PlannerParams params;
  params.iterations = int32_t(parse_int("--iters", a.iters, 1, 1000000));
  params.margin_m = parse_nonnegative_float("--margin", a.margin);
  params = params_for(kind, params);
  if (a.k_nearest && kind == PlannerKind::kRrt)
    throw InputError("--k-nearest", "--planner rrt", "--planner rrtstar or informed");
  params.k_nearest = a.k_nearest;
  params.k_scale = parse_nonnegative_float("--k-scale", a.k_scale);
  if (!(params.k_scale > 1.0f && params.k_scale <= 1000.0f))
    throw InputError("--k-scale", quoted(a.k_scale), "> 1 and <= 1000");
  PlanEventRequest events;
  if (!a.events.empty()) {
    events.problems = {0};  // plan runs one problem: it is the one logged
    events.capacity =
        int32_t(parse_int("--events-capacity", a.events_capacity, 0, kMaxEventCapacity));
  }
  const Backend backend = parse_backend(a.backend);
  check_writable_output("--out", a.out);
  if (!a.events.empty()) {
    check_writable_output("--events", a.events);
    if (a.events == a.out)
      throw InputError("--events", quoted(a.events), "a file other than --out");
  }

  const MapWorld world = build_named_map(backend, map);
  const std::vector<PlanProblem> problems = {problem_for_map(world, seed)};
  std::vector<PlanEventLog> logs;
  const PlanBatchResult res = plan_batch(backend, world.view(), problems, params, events, &logs);
  const PlanResult& r = res.runs.front();
  nlohmann::json j =
      run_json(named_map_name(map), planner_name(kind), seed, params.iterations, r, res.wall_ms);
  j["k_nearest"] = params.rewire && params.k_nearest;
  AtomicFileSet files;
  auto write = [&files](const std::string& path, const nlohmann::json& doc, int indent) {
    std::ofstream f(files.temp_path_for(path));
    f << doc.dump(indent) << "\n";
    if (!f) throw std::runtime_error("cannot write " + path);
  };
  write(a.out, j, 2);
  if (!a.events.empty())
    write(a.events,
          plan_events_json(named_map_name(map), planner_name(kind), params, problems, res, logs),
          -1);  // compact: a log holds thousands of records
  files.commit();
  if (a.quiet) return;
  std::printf("%s%s on %s, seed %llu, %d iterations on %s: %s", planner_name(kind),
              params.rewire && params.k_nearest ? " (k-nearest)" : "", named_map_name(map),
              static_cast<unsigned long long>(seed), r.stats.iterations, backend_name(backend),
              r.stats.success ? "solved" : "no solution");
  if (r.stats.success) std::printf(", cost %.4f m", double(r.stats.cost_m));
  std::printf(" (%d nodes, %d rewires, %lld edge checks, %.2f ms)\n", r.stats.nodes,
              r.stats.rewires, static_cast<long long>(r.stats.edge_checks), res.wall_ms);
  for (const Vec3& p : r.path)
    std::printf("  %.4f %.4f %.4f\n", double(p.x), double(p.y), double(p.z));
  std::printf("wrote %s\n", a.out.c_str());
  if (!logs.empty()) {
    const PlanEventLog& log = logs.front();
    std::printf("wrote %s (%lld events", a.events.c_str(), static_cast<long long>(log.produced));
    if (!log.complete())
      std::printf("; the first %lld kept, %lld dropped: raise --events-capacity",
                  static_cast<long long>(log.events.size()), static_cast<long long>(log.dropped()));
    std::printf(")\n");
  }
}

}  // namespace

void add_plan_command(CLI::App& app) {
  auto args = std::make_shared<PlanArgs>();
  CLI::App* cmd = app.add_subcommand("plan", "plan one path on a named map and write it as JSON");
  cmd->add_option("--map", args->map, "empty, forest_sparse, forest_dense or window")->required();
  cmd->add_option("--planner", args->planner, "rrt, rrtstar or informed")->required();
  cmd->add_option("--seed", args->seed, "run seed, 64-bit")->required();
  cmd->add_option("--iters", args->iters, "iterations (default 4000)");
  cmd->add_option("--margin", args->margin,
                  "clearance margin over the 0.35 m robot radius, metres (default 0; 0.13 makes "
                  "edges sound against the voxel obstacles)");
  cmd->add_flag("--k-nearest", args->k_nearest,
                "k-nearest RRT*: rewire among the k(n) = ceil(s e (1 + 1/3) log n) nearest nodes "
                "instead of the radius ball (rrtstar and informed)");
  cmd->add_option("--k-scale", args->k_scale, "s in k(n), > 1 (default 1.1)");
  cmd->add_option("--events", args->events,
                  "also write the run's event log (tree growth, per iteration) to FILE.json");
  cmd->add_option("--events-capacity", args->events_capacity,
                  "records the event log keeps (default 0: 4 (iters + 1) + 64); the rest are "
                  "counted as dropped");
  cmd->add_option("--backend", args->backend, "auto, cpu or cuda (default auto)");
  cmd->add_option("--out", args->out, "output FILE.json")->required();
  cmd->add_flag("--quiet", args->quiet, "print nothing on success");
  cmd->callback([args] { run_plan(*args); });
}

}  // namespace aerobatch::cli
