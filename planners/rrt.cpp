#include "planners/rrt.h"

#include <chrono>

#include "host/buffer.h"
#include "host/error.h"
#include "host/memory.h"
#include "host/parallel_for.h"

namespace aerobatch {

const char* planner_name(PlannerKind k) {
  switch (k) {
    case PlannerKind::kRrt: return "rrt";
    case PlannerKind::kRrtStar: return "rrtstar";
    case PlannerKind::kInformed: return "informed";
  }
  return "?";
}

PlannerKind parse_planner(const std::string& name, const std::string& field) {
  for (PlannerKind k : {PlannerKind::kRrt, PlannerKind::kRrtStar, PlannerKind::kInformed})
    if (name == planner_name(k)) return k;
  throw InputError(field, quoted(name), "rrt, rrtstar or informed");
}

PlannerParams params_for(PlannerKind kind, PlannerParams base) {
  base.rewire = kind != PlannerKind::kRrt;
  base.informed = kind == PlannerKind::kInformed;
  return base;
}

double radius_volume_m3(double free_volume_m3, Vec3 lo, Vec3 hi) {
  const double box = double(hi.x - lo.x) * double(hi.y - lo.y) * double(hi.z - lo.z);
  return free_volume_m3 > box ? free_volume_m3 : box;
}

PlanProblem problem_for_map(const MapWorld& w, uint64_t seed) {
  PlanProblem p;
  p.start_m = w.spec.scenario.start_m;
  p.goal_m = w.spec.scenario.goal_m;
  p.box_lo_m = w.low_m();
  p.box_hi_m = w.high_m();
  p.world = 0;
  p.seed = seed;
  p.stream_index = 0;
  p.mu_m3 = radius_volume_m3(w.free_volume_m3, p.box_lo_m, p.box_hi_m);
  return p;
}

std::vector<PlanProblem> problems_for_batch(const WorldBatch& batch, uint64_t seed) {
  std::vector<PlanProblem> out;
  const Vec3 lo = batch.spec().low_m(), hi = batch.spec().high_m();
  for (int64_t e = 0; e < batch.size(); ++e) {
    const WorldInfo& w = batch.info()[size_t(e)];
    PlanProblem p;
    p.start_m = w.scenario.start_m;
    p.goal_m = w.scenario.goal_m;
    p.box_lo_m = lo;
    p.box_hi_m = hi;
    p.world = int32_t(e);
    p.seed = seed;
    p.stream_index = w.index;
    p.mu_m3 = radius_volume_m3(w.free_volume_m3, lo, hi);
    out.push_back(p);
  }
  return out;
}

void validate_planner_params(const PlannerParams& p) {
  auto num = [](double v) { return std::to_string(v); };
  if (p.iterations < 1 || p.iterations > 1000000)
    throw InputError("iterations", num(p.iterations), "1..1000000");
  if (!(p.eta_m > 0.0f)) throw InputError("eta", num(p.eta_m), "> 0");
  if (!(p.goal_bias >= 0.0f && p.goal_bias <= 1.0f))
    throw InputError("goal_bias", num(p.goal_bias), "0..1");
  if (!(p.goal_tolerance_m >= 0.0f))
    throw InputError("goal_tolerance", num(p.goal_tolerance_m), ">= 0");
  if (!(p.robot_radius_m >= 0.0f)) throw InputError("robot_radius", num(p.robot_radius_m), ">= 0");
  if (!(p.margin_m >= 0.0f)) throw InputError("margin", num(p.margin_m), ">= 0");
  if (!(p.gamma_scale > 1.0f)) throw InputError("gamma_scale", num(p.gamma_scale), "> 1");
  if (p.max_waypoints < 2) throw InputError("max_waypoints", num(p.max_waypoints), ">= 2");
  if (p.max_history < 1) throw InputError("max_history", num(p.max_history), ">= 1");
  if (p.max_trace_steps < 1) throw InputError("max_trace_steps", num(p.max_trace_steps), ">= 1");
}

uint64_t plan_batch_bytes(int64_t n_plans, const PlannerParams& params, const std::string& field,
                          const std::string& value) {
  const uint64_t cells =
      checked_mul(uint64_t(n_plans), uint64_t(params.iterations) + 1, field, value);
  const uint64_t per_node = 5 * sizeof(float) + 3 * sizeof(int32_t) + sizeof(uint8_t);
  const uint64_t per_env = uint64_t(params.max_waypoints) * sizeof(Vec3) +
                           uint64_t(params.max_history) * sizeof(HistoryEntry) +
                           sizeof(PlanProblem) + sizeof(PlanStats);
  return checked_mul(cells, per_node, field, value) +
         checked_mul(uint64_t(n_plans), per_env, field, value);
}

PlanBatchResult plan_batch(Backend backend, const EsdfBatchView& worlds,
                           const std::vector<PlanProblem>& problems, const PlannerParams& params) {
  validate_planner_params(params);
  for (const PlanProblem& pr : problems)
    if (pr.world < 0 || pr.world >= worlds.n_envs)
      throw InputError("world", std::to_string(pr.world),
                       "0.." + std::to_string(worlds.n_envs - 1));
  PlanBatchResult out;
  const int64_t n = int64_t(problems.size());
  if (n == 0) return out;
  const int64_t max_nodes = int64_t(params.iterations) + 1;
  const int64_t cells = n * max_nodes;
  // refuse a batch whose trees cannot fit rather than fail inside an allocation
  const std::string request =
      std::to_string(n) + " plans of " + std::to_string(params.iterations) + " iterations";
  require_memory(backend, plan_batch_bytes(n, params, "iterations", request), "iterations",
                 request);
  Buffer<float> x(backend, cells), y(backend, cells), z(backend, cells), cost(backend, cells),
      near_d(backend, cells);
  Buffer<int32_t> parent(backend, cells), first_child(backend, cells), next_sibling(backend, cells),
      near_idx(backend, cells);
  Buffer<uint8_t> in_goal(backend, cells);
  Buffer<PlanProblem> d_problems = buffer_from_host(backend, problems);
  Buffer<PlanStats> d_stats(backend, n);
  Buffer<Vec3> d_wp(backend, n * params.max_waypoints);
  Buffer<HistoryEntry> d_hist(backend, n * params.max_history);

  TreeView tv{x.data(),
              y.data(),
              z.data(),
              cost.data(),
              parent.data(),
              first_child.data(),
              next_sibling.data(),
              in_goal.data(),
              near_idx.data(),
              near_d.data(),
              1,
              max_nodes};
  if (backend == Backend::kCuda) {  // node-major: a warp's envs read consecutive words
    tv.node_stride = n;
    tv.env_stride = 1;
  }
  RrtBody body{worlds, d_problems.data(), params, tv, d_stats.data(), d_wp.data(), d_hist.data()};
  detail::backend_synchronize(backend);
  const auto t0 = std::chrono::steady_clock::now();
  parallel_for(backend, n, body);
  detail::backend_synchronize(backend);
  const auto t1 = std::chrono::steady_clock::now();
  out.wall_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();

  const std::vector<PlanStats> stats = d_stats.to_host();
  const std::vector<Vec3> wp = d_wp.to_host();
  const std::vector<HistoryEntry> hist = d_hist.to_host();
  out.runs.resize(size_t(n));
  for (int64_t e = 0; e < n; ++e) {
    PlanResult& r = out.runs[size_t(e)];
    r.stats = stats[size_t(e)];
    const auto w0 = wp.begin() + e * params.max_waypoints;
    r.path.assign(w0, w0 + r.stats.n_waypoints);
    const auto h0 = hist.begin() + e * params.max_history;
    r.history.assign(h0, h0 + r.stats.n_history);
  }
  return out;
}

}  // namespace aerobatch
