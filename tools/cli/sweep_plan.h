// The work list of `aerobatch sweep`: the flags (or a JSON config with the same fields) parsed and
// checked into maps x planners, each (map, planner) pair a cell of runs.
//
// Runs of a cell. A named map (empty, forest_sparse, forest_dense, window) has one world, so its
// runs are the seeds FIRST..END-1 of --seeds. A family map F:N (forest:64) is worlds 0..N-1 of
// family F (world seed --world-seed, default grid and parameters); its runs are every (world,
// seed) pair, world-major: run r of the cell plans world r / S with planner seed FIRST + r % S
// (S = END - FIRST). World k is the same whatever batch it is generated in and its run uses
// RandomStream index k (planners/rrt.h problems_for_batch), so run (world, seed) does not depend
// on which other runs share its batch: that is what lets --resume and MPI ranks plan any subset.
//
// Config and flags: a flag given on the command line overrides the same field of --config.
//
// Near set: --near ball|k-nearest and --k-scale set PlannerParams::k_nearest and k_scale in
// SweepPlan::base for every planner of the sweep (params_for keeps them; RRT, without rewiring,
// ignores them). Each run record says the sweep's mode ("near"), and --resume refuses records of
// another mode.
#pragma once

#include <cstdint>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "envs/families/world_spec.h"
#include "envs/maps/named_maps.h"
#include "host/backend.h"
#include "planners/rrt.h"

namespace aerobatch::cli {

// The fields as text, exactly as the flags hold them (defaults included).
struct SweepArgs {
  std::string maps = "empty,forest_sparse,forest_dense,window", planners = "rrt,rrtstar,informed",
              seeds = "1000:1040", iters = "4000", margin = "0", backend = "auto", world_seed = "0",
              out, config, batch = "auto", overlap = "auto", near = "ball", k_scale = "1.1";
  bool resume = false, quiet = false, progress = false;
  std::set<std::string> given;        // fields set explicitly on the command line ("maps"...)
  std::set<std::string> from_config;  // fields apply_sweep_config filled
};

// The fields a config file may hold (the flags' names without "--").
const std::vector<std::string>& sweep_config_keys();

// Fills the fields of `args` not in args.given from the JSON object `text` (read from `path`,
// which error messages name). Throws InputError for malformed JSON, an unknown key (naming it) or
// a value of the wrong type.
void apply_sweep_config(SweepArgs& args, const std::string& text, const std::string& path);

struct SweepMap {
  std::string name;  // as written in runs.jsonl: "forest_dense", or "forest:64" for a family
  bool is_family = false;
  NamedMap named = NamedMap::kEmpty;
  Family family = Family::kEmpty;
  int64_t worlds = 1;  // N of F:N; 1 for a named map
};

struct SweepCell {
  size_t map = 0;  // index into SweepPlan::maps
  PlannerKind planner = PlannerKind::kRrt;
  int64_t runs = 0;  // worlds x seeds
};

// A run's identity: what --resume matches and what paired comparisons pair on.
struct RunKey {
  std::string map, planner;
  uint64_t world = 0, seed = 0;
  bool operator<(const RunKey& o) const {
    return std::tie(map, planner, world, seed) < std::tie(o.map, o.planner, o.world, o.seed);
  }
};

struct SweepPlan {
  std::vector<SweepMap> maps;
  std::vector<PlannerKind> planners;
  uint64_t seed_first = 0, seed_end = 0;  // seeds first..end-1
  uint64_t world_seed = 0;
  PlannerParams base;
  Backend backend = Backend::kCpu;
  std::string out, seeds_text, iters_text;
  bool resume = false, quiet = false, progress = false;
  // a named map's cells planned as one batch (--batch map; auto: on the CUDA backend)
  bool fuse_maps = false;
  // the next named map's batch planned on another thread while this one's records are built
  // (--overlap on; auto: on the CUDA backend, where the GPU plans while the CPU builds records)
  bool plan_ahead = false;

  // "ball" or "k-nearest": base.k_nearest as --near and runs.jsonl spell it
  const char* near_name() const { return base.k_nearest ? "k-nearest" : "ball"; }
  uint64_t seed_count() const { return seed_end - seed_first; }
  // maps x planners, map-major: the order of runs.jsonl and of every report
  std::vector<SweepCell> cells() const;
  uint64_t world_of(int64_t run) const { return uint64_t(run) / seed_count(); }
  uint64_t seed_of(int64_t run) const { return seed_first + uint64_t(run) % seed_count(); }
  RunKey key_of(const SweepCell& c, int64_t run) const;
  // the spec of a family map's worlds (the family's defaults, grid 80x80x24 at 0.5 m)
  WorldSpec world_spec(const SweepMap& m) const;
};

// Parses and checks every field (InputError naming the flag) and the batch memory of the largest
// cell when split over `ranks` processes; creates nothing.
SweepPlan make_sweep_plan(const SweepArgs& args, int ranks = 1);

}  // namespace aerobatch::cli
