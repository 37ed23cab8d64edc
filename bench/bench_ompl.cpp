// bench_ompl: a peer in the same process. OMPL's RRT* and Informed RRT* plan on the prototype's
// four maps with this project's sound edge check as their motion validator, beside our planners
// on the same maps, settings and iteration budget, one plan at a time on one thread: mean cost
// +- 95 % CI, success, ms per plan and edge checks per plan for each, and the difference of the
// means (Welch: the two draw from unrelated random streams, so runs do not pair).
//
// OMPL's settings are FACTS.md's: range (eta) 2.0, goal bias 0.05, goal tolerance 1.0, the RRT*
// ball (k-nearest off) with rewire factor 1.1, its defaults otherwise (Informed RRT* prunes the
// tree, as OMPL's InformedRRTstar does by default), exactly --iters loop iterations, a path-length
// objective that is never satisfied (so every plan runs all of them), the sampling box = the box
// of voxel centres. A state is valid where the zero-length edge at it is free, so OMPL and ours
// share one notion of collision. OMPL seeds its random numbers once per process (ompl::RNG::
// setSeed): its runs are reproducible for the same command, not one by one.
#include <ompl/base/MotionValidator.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/config.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/rrt/InformedRRTstar.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "envs/maps/named_maps.h"
#include "host/atomic_file.h"
#include "host/device_info.h"
#include "host/error.h"
#include "planners/edge_trace.h"
#include "planners/rrt.h"
#include "planners/stats.h"

namespace ob = ompl::base;
namespace og = ompl::geometric;
using namespace aerobatch;

namespace {

Vec3 point_of(const ob::State* s) {
  const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
  return make_vec3(float(v->values[0]), float(v->values[1]), float(v->values[2]));
}

// Our edge check (planners/edge_trace.h, the planners' own) as OMPL's motion validator.
class TracedMotionValidator : public ob::MotionValidator {
 public:
  TracedMotionValidator(const ob::SpaceInformationPtr& si, EsdfEnvField<> field, float clearance_m,
                        int32_t max_steps)
      : ob::MotionValidator(si), field_(field), clearance_m_(clearance_m), max_steps_(max_steps) {}

  bool checkMotion(const ob::State* a, const ob::State* b) const override {
    const bool free = check(a, b).free;
    (free ? valid_ : invalid_)++;
    return free;
  }
  // the last free state: free_length_m from a (planners/edge_trace.h), as a fraction of a-b
  bool checkMotion(const ob::State* a, const ob::State* b,
                   std::pair<ob::State*, double>& last_valid) const override {
    const EdgeCheckResult r = check(a, b);
    (r.free ? valid_ : invalid_)++;
    if (!r.free) {
      const double length = si_->distance(a, b);
      last_valid.second = length > 0.0 ? std::min(1.0, double(r.free_length_m) / length) : 0.0;
      if (last_valid.first)
        si_->getStateSpace()->interpolate(a, b, last_valid.second, last_valid.first);
    }
    return r.free;
  }
  bool state_free(const ob::State* s) const { return check(s, s).free; }

 private:
  EdgeCheckResult check(const ob::State* a, const ob::State* b) const {
    return check_edge(field_, point_of(a), point_of(b), clearance_m_, max_steps_);
  }
  EsdfEnvField<> field_;
  float clearance_m_;
  int32_t max_steps_;
};

struct Run {
  bool success = false;
  double cost_m = 0.0, ms = 0.0;
  int64_t edge_checks = 0, iterations = 0;
};

Run plan_ompl(const MapWorld& w, PlannerKind kind, const PlannerParams& p) {
  auto space = std::make_shared<ob::RealVectorStateSpace>(3);
  ob::RealVectorBounds bounds(3);
  const Vec3 lo = w.low_m(), hi = w.high_m();
  bounds.setLow(0, lo.x), bounds.setLow(1, lo.y), bounds.setLow(2, lo.z);
  bounds.setHigh(0, hi.x), bounds.setHigh(1, hi.y), bounds.setHigh(2, hi.z);
  space->setBounds(bounds);
  auto si = std::make_shared<ob::SpaceInformation>(space);
  auto mv = std::make_shared<TracedMotionValidator>(
      si, esdf_env_field<>(w.view(), 0), p.robot_radius_m + p.margin_m, p.max_trace_steps);
  si->setMotionValidator(mv);
  si->setStateValidityChecker([mv](const ob::State* s) { return mv->state_free(s); });
  si->setup();

  ob::ScopedState<> start(space), goal(space);
  const Vec3 s = w.spec.scenario.start_m, g = w.spec.scenario.goal_m;
  start[0] = s.x, start[1] = s.y, start[2] = s.z;
  goal[0] = g.x, goal[1] = g.y, goal[2] = g.z;
  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  pdef->setStartAndGoalStates(start, goal, p.goal_tolerance_m);
  auto objective = std::make_shared<ob::PathLengthOptimizationObjective>(si);
  objective->setCostThreshold(ob::Cost(0.0));  // never met: every iteration runs
  pdef->setOptimizationObjective(objective);

  std::shared_ptr<og::RRTstar> planner = kind == PlannerKind::kInformed
                                             ? std::make_shared<og::InformedRRTstar>(si)
                                             : std::make_shared<og::RRTstar>(si);
  planner->setRange(p.eta_m);
  planner->setGoalBias(p.goal_bias);
  planner->setRewireFactor(p.gamma_scale);
  planner->setKNearest(false);
  planner->setProblemDefinition(pdef);
  planner->setup();

  ob::IterationTerminationCondition iterations(unsigned(p.iterations));
  const auto t0 = std::chrono::steady_clock::now();
  const ob::PlannerStatus status = planner->solve(iterations);
  const auto t1 = std::chrono::steady_clock::now();
  Run r;
  r.ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  r.iterations = planner->numIterations();
  r.edge_checks = int64_t(mv->getValidMotionCount() + mv->getInvalidMotionCount());
  r.success = status == ob::PlannerStatus::EXACT_SOLUTION && pdef->hasExactSolution();
  if (r.success) r.cost_m = pdef->getSolutionPath()->as<og::PathGeometric>()->length();
  return r;
}

Run plan_ours(const MapWorld& w, PlannerKind kind, const PlannerParams& base, uint64_t seed) {
  const PlanBatchResult b =
      plan_batch(Backend::kCpu, w.view(), {problem_for_map(w, seed)}, params_for(kind, base));
  const PlanStats& st = b.runs[0].stats;
  Run r;
  r.success = st.success != 0;
  r.cost_m = st.cost_m;
  r.ms = b.wall_ms;
  r.edge_checks = st.edge_checks;
  r.iterations = st.iterations;
  return r;
}

struct Summary {
  int64_t runs = 0, solved = 0;
  MeanCi cost;
  double median_ms = 0.0, mean_edge_checks = 0.0, mean_iterations = 0.0;
  std::vector<double> costs;
};

Summary summarise(const std::vector<Run>& runs) {
  Summary s;
  s.runs = int64_t(runs.size());
  std::vector<double> ms;
  for (const Run& r : runs) {
    ms.push_back(r.ms);
    s.mean_edge_checks += double(r.edge_checks) / double(runs.size());
    s.mean_iterations += double(r.iterations) / double(runs.size());
    if (!r.success) continue;
    ++s.solved;
    s.costs.push_back(r.cost_m);
  }
  s.cost = mean_ci(s.costs);
  std::sort(ms.begin(), ms.end());
  if (!ms.empty()) s.median_ms = ms[ms.size() / 2];
  return s;
}

nlohmann::json to_json(const Summary& s) {
  return {{"runs", s.runs},
          {"solved", s.solved},
          {"cost_mean_m", s.cost.mean},
          {"cost_ci95_m", s.cost.half_width},
          {"median_ms_per_plan", s.median_ms},
          {"mean_edge_checks", s.mean_edge_checks},
          {"mean_iterations", s.mean_iterations}};
}

// "FIRST:END": decimal digits only (no sign, so "0:-1" cannot wrap to a huge range), FIRST < END,
// at most 1,000,000 seeds (the sweep's limit)
std::pair<uint64_t, uint64_t> parse_seeds(const std::string& text) {
  const auto refuse = [&] {
    return InputError("--seeds", aerobatch::quoted(text),
                      "FIRST:END with 0 <= FIRST < END and at most 1000000 seeds");
  };
  const size_t colon = text.find(':');
  if (colon == std::string::npos) throw refuse();
  const auto number = [&](const std::string& part) {
    if (part.empty() || part.size() > 19 ||
        part.find_first_not_of("0123456789") != std::string::npos)
      throw refuse();
    return uint64_t(std::stoull(part));
  };
  const uint64_t first = number(text.substr(0, colon)), end = number(text.substr(colon + 1));
  if (!(first < end) || end - first > 1000000) throw refuse();
  return {first, end};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_ompl: OMPL's RRT* and Informed RRT* beside ours, same maps, same edge check"};
  std::vector<std::string> maps{"empty", "forest_sparse", "forest_dense", "window"};
  std::vector<std::string> planners{"rrtstar", "informed"};
  std::string seeds_text = "1000:1040", json_path = "bench_ompl.json";
  int iterations = 4000;
  unsigned ompl_seed = 1;
  bool ours = true;
  app.add_option("--maps", maps, "named maps (empty, forest_sparse, forest_dense, window)")
      ->delimiter(',');
  app.add_option("--planners", planners, "rrtstar and/or informed")->delimiter(',');
  app.add_option("--seeds", seeds_text,
                 "FIRST:END: our runs' seeds; OMPL makes as many runs (default 1000:1040, "
                 "FACTS.md's)");
  app.add_option("--iters", iterations, "iterations per plan")->check(CLI::Range(1, 1000000));
  app.add_option("--ompl-seed", ompl_seed, "OMPL's process seed (ompl::RNG::setSeed)")
      ->check(CLI::Range(1u, 4294967295u));
  app.add_flag("!--no-ours", ours, "OMPL only");
  app.add_option("--json", json_path, "JSON output");
  CLI11_PARSE(app, argc, argv);

  try {
    const auto [first, end] = parse_seeds(seeds_text);
    std::vector<NamedMap> map_ids;
    for (const std::string& m : maps) map_ids.push_back(parse_named_map(m, "--maps"));
    std::vector<PlannerKind> kinds;
    for (const std::string& k : planners) {
      kinds.push_back(parse_planner(k, "--planners"));
      if (kinds.back() == PlannerKind::kRrt)
        throw InputError("--planners", aerobatch::quoted(k),
                         "rrtstar or informed (OMPL's RRT stops at its first solution)");
    }
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    ompl::RNG::setSeed(ompl_seed);  // before any planner exists
    PlannerParams params;
    params.iterations = iterations;

    nlohmann::json out;
    out["cpu"] = cpu_model_name();
    out["threads"] = 1;
    out["ompl_version"] = OMPL_VERSION;
    out["workload"] = {{"seeds", seeds_text},
                       {"iterations", iterations},
                       {"ompl_seed", ompl_seed},
                       {"eta_m", params.eta_m},
                       {"goal_bias", params.goal_bias},
                       {"goal_tolerance_m", params.goal_tolerance_m},
                       {"robot_radius_m", params.robot_radius_m},
                       {"rewire_factor", params.gamma_scale}};
    std::printf("%-14s %-9s %-5s %9s %20s %8s %10s %12s\n", "map", "planner", "who", "runs",
                "cost (m) +- 95%", "solved", "ms/plan", "edge checks");
    for (NamedMap m : map_ids) {
      const MapWorld w = build_named_map(Backend::kCpu, m);
      for (PlannerKind kind : kinds) {
        std::vector<Run> peer, mine;
        for (uint64_t seed = first; seed < end; ++seed) {
          peer.push_back(plan_ompl(w, kind, params));
          if (ours) mine.push_back(plan_ours(w, kind, params, seed));
        }
        nlohmann::json cell = {{"map", named_map_name(m)}, {"planner", planner_name(kind)}};
        const auto row = [&](const char* who, const Summary& s) {
          std::printf("%-14s %-9s %-5s %9lld %12.2f +- %5.2f %7.2f%% %10.2f %12.0f\n",
                      named_map_name(m), planner_name(kind), who, (long long)s.runs, s.cost.mean,
                      s.cost.half_width, 100.0 * double(s.solved) / double(s.runs), s.median_ms,
                      s.mean_edge_checks);
          cell[who] = to_json(s);
        };
        const Summary sp = summarise(peer);
        row("ompl", sp);
        if (ours) {
          const Summary sm = summarise(mine);
          row("ours", sm);
          if (sm.costs.size() >= 2 && sp.costs.size() >= 2) {
            const WelchDiff d = welch_diff(sm.costs, sp.costs);
            std::printf("%-14s %-9s ours - ompl: %+.3f +- %.3f m (t = %.1f, df %lld); time %.2fx\n",
                        named_map_name(m), planner_name(kind), d.diff, d.half_width, d.t,
                        (long long)d.df, sm.median_ms / sp.median_ms);
            cell["ours_minus_ompl"] = {{"cost_m", d.diff},
                                       {"ci95_m", d.half_width},
                                       {"t", d.t},
                                       {"df", d.df},
                                       {"time_ratio", sm.median_ms / sp.median_ms}};
          }
        }
        std::fflush(stdout);
        out["cells"].push_back(cell);
      }
    }
    AtomicFileSet files;  // no half-written JSON
    std::ofstream f(files.temp_path_for(json_path));
    f << out.dump(2) << "\n";
    f.close();
    if (!f)
      throw InputError("--json", aerobatch::quoted(json_path), "a file in a writable directory");
    files.commit();
    std::printf("wrote %s\n", json_path.c_str());
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
