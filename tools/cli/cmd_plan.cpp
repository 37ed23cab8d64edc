// aerobatch plan: one planner run on one named map; prints the path and writes it as JSON.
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
  bool quiet = false;
};

void run_plan(const PlanArgs& a) {
  const NamedMap map = parse_named_map(a.map, "--map");
  const PlannerKind kind = parse_planner(a.planner, "--planner");
  const uint64_t seed = parse_uint64("--seed", a.seed);
  PlannerParams params;
  params.iterations = int32_t(parse_int("--iters", a.iters, 1, 1000000));
  params.margin_m = parse_nonnegative_float("--margin", a.margin);
  params = params_for(kind, params);
  const Backend backend = parse_backend(a.backend);
  check_writable_output("--out", a.out);

  const MapWorld world = build_named_map(backend, map);
  const PlanBatchResult res =
      plan_batch(backend, world.view(), {problem_for_map(world, seed)}, params);
  const PlanResult& r = res.runs.front();
  const nlohmann::json j =
      run_json(named_map_name(map), planner_name(kind), seed, params.iterations, r, res.wall_ms);
  AtomicFileSet files;
  {
    std::ofstream f(files.temp_path_for(a.out));
    f << j.dump(2) << "\n";
    if (!f) throw std::runtime_error("cannot write " + a.out);
  }
  files.commit();
  if (a.quiet) return;
  std::printf("%s on %s, seed %llu, %d iterations on %s: %s", planner_name(kind),
              named_map_name(map), static_cast<unsigned long long>(seed), r.stats.iterations,
              backend_name(backend), r.stats.success ? "solved" : "no solution");
  if (r.stats.success) std::printf(", cost %.4f m", double(r.stats.cost_m));
  std::printf(" (%d nodes, %d rewires, %lld edge checks, %.2f ms)\n", r.stats.nodes,
              r.stats.rewires, static_cast<long long>(r.stats.edge_checks), res.wall_ms);
  for (const Vec3& p : r.path)
    std::printf("  %.4f %.4f %.4f\n", double(p.x), double(p.y), double(p.z));
  std::printf("wrote %s\n", a.out.c_str());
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
  cmd->add_option("--backend", args->backend, "auto, cpu or cuda (default auto)");
  cmd->add_option("--out", args->out, "output FILE.json")->required();
  cmd->add_flag("--quiet", args->quiet, "print nothing on success");
  cmd->callback([args] { run_plan(*args); });
}

}  // namespace aerobatch::cli
