#include "planners/rrt.h"

#include <chrono>
#include <cstdlib>
#include <string>

#include "host/buffer.h"
#include "host/error.h"
#include "host/memory.h"
#include "host/parallel_for.h"

namespace aerobatch {

// RrtBody::variant holds PlannerKind values: 1 and 2 rewire, 2 samples the informed set
static_assert(int32_t(PlannerKind::kRrt) == 0 && int32_t(PlannerKind::kRrtStar) == 1 &&
                  int32_t(PlannerKind::kInformed) == 2,
              "RrtBody::variant relies on these values");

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
  if (p.iterations < 1 || p.iterations > 1000000)
    throw InputError("iterations", number_text(p.iterations), "1..1000000");
  if (!(p.eta_m > 0.0f)) throw InputError("eta", number_text(p.eta_m), "> 0");
  if (!(p.goal_bias >= 0.0f && p.goal_bias <= 1.0f))
    throw InputError("goal_bias", number_text(p.goal_bias), "0..1");
  if (!(p.goal_tolerance_m >= 0.0f))
    throw InputError("goal_tolerance", number_text(p.goal_tolerance_m), ">= 0");
  if (!(p.robot_radius_m >= 0.0f))
    throw InputError("robot_radius", number_text(p.robot_radius_m), ">= 0");
  if (!(p.margin_m >= 0.0f)) throw InputError("margin", number_text(p.margin_m), ">= 0");
  if (!(p.gamma_scale > 1.0f)) throw InputError("gamma_scale", number_text(p.gamma_scale), "> 1");
  if (!(p.k_scale > 1.0f && p.k_scale <= 1000.0f))
    throw InputError("k_scale", number_text(p.k_scale), "> 1 and <= 1000");
  if (p.max_waypoints < 2) throw InputError("max_waypoints", number_text(p.max_waypoints), ">= 2");
  if (p.max_history < 1) throw InputError("max_history", number_text(p.max_history), ">= 1");
  if (p.max_trace_steps < 1)
    throw InputError("max_trace_steps", number_text(p.max_trace_steps), ">= 1");
}

uint64_t plan_batch_bytes(int64_t n_plans, const PlannerParams& params, const std::string& field,
                          const std::string& value) {
  const uint64_t cells =
      checked_mul(uint64_t(n_plans), uint64_t(params.iterations) + 1, field, value);
  // x, y, z, cost, near_d; parent, first_child, next_sibling, goal_ids, near_idx; and with the
  // grid: sorted, node_cell
  const uint64_t per_node =
      5 * sizeof(float) + 5 * sizeof(int32_t) + (params.node_grid ? 2 * sizeof(int32_t) : 0);
  const uint64_t per_env = uint64_t(params.max_waypoints) * sizeof(Vec3) +
                           uint64_t(params.max_history) * sizeof(HistoryEntry) +
                           sizeof(PlanProblem) + sizeof(PlanStats) +
                           (params.node_grid ? (kNodeGridMaxCells + 1) * sizeof(int32_t) : 0);
  return checked_mul(cells, per_node, field, value) +
         checked_mul(uint64_t(n_plans), per_env, field, value);
}

namespace {

// Copies the final trees of the logged envs out of the batch's tree buffers: item = slot x node.
struct TreeGatherBody {
  TreeView tree;
  const int64_t* env_of_slot;  // (n_slots)
  const PlanStats* stats;      // (n_envs)
  int64_t max_nodes;
  Vec3* position;  // (n_slots x max_nodes)
  int32_t* parent;
  float* cost;

  AB_HD void operator()(int64_t c) const {
    const int64_t e = env_of_slot[c / max_nodes], i = c % max_nodes;
    if (i >= stats[e].nodes) return;  // never read a node the run did not write
    const int64_t o = e * tree.env_stride + i * tree.node_stride;
    position[c] = make_vec3(tree.x[o], tree.y[o], tree.z[o]);
    parent[c] = tree.parent[o];
    cost[c] = tree.cost[o];
  }
};

// Packs each run's waypoints and history (the first n_waypoints / n_history of its fixed-size
// slots) back to back at its offsets, so that only what the runs wrote crosses to the host.
struct PackRunsBody {
  const PlanStats* stats;
  const Vec3* waypoints;
  const HistoryEntry* history;
  const int64_t* wp_offset;    // (n)
  const int64_t* hist_offset;  // (n)
  int32_t max_waypoints, max_history;
  Vec3* wp_out;
  HistoryEntry* hist_out;

  AB_HD void operator()(int64_t e) const {
    const PlanStats& st = stats[e];
    for (int32_t i = 0; i < st.n_waypoints; ++i)
      wp_out[wp_offset[e] + i] = waypoints[e * max_waypoints + i];
    for (int32_t i = 0; i < st.n_history; ++i)
      hist_out[hist_offset[e] + i] = history[e * max_history + i];
  }
};

}  // namespace

namespace detail {

int32_t near_chunk_from_environment() {
  const char* near = std::getenv("AEROBATCH_NEAR_CHECKS");
  const std::string form = near ? near : "chunked";
  if (form != "chunked" && form != "serial")
    throw InputError("AEROBATCH_NEAR_CHECKS", quoted(form), "chunked or serial (unset: chunked)");
  return form == "serial" ? 1 : 0;
}

}  // namespace detail

namespace {

PlanBatchResult plan_batch_impl(Backend backend, const EsdfBatchView& worlds,
                                const std::vector<PlanProblem>& problems,
                                const PlannerParams& params, const PlanEventRequest& events,
                                std::vector<PlanEventLog>* logs,
                                const std::vector<PlannerKind>* kinds, PlanKernel kernel);

}  // namespace

PlanBatchResult plan_batch(Backend backend, const EsdfBatchView& worlds,
                           const std::vector<PlanProblem>& problems, const PlannerParams& params,
                           PlanKernel kernel) {
  return plan_batch_impl(backend, worlds, problems, params, PlanEventRequest(), nullptr, nullptr,
                         kernel);
}

PlanBatchResult plan_batch(Backend backend, const EsdfBatchView& worlds,
                           const std::vector<PlanProblem>& problems, const PlannerParams& params,
                           const PlanEventRequest& events, std::vector<PlanEventLog>* logs,
                           PlanKernel kernel) {
  return plan_batch_impl(backend, worlds, problems, params, events, logs, nullptr, kernel);
}

PlanBatchResult plan_batch(Backend backend, const EsdfBatchView& worlds,
                           const std::vector<PlanProblem>& problems, const PlannerParams& params,
                           const std::vector<PlannerKind>& kinds, PlanKernel kernel) {
  if (kinds.size() != problems.size())
    throw InputError("kinds", std::to_string(kinds.size()) + " planner kinds",
                     "one per problem (" + std::to_string(problems.size()) + ")");
  return plan_batch_impl(backend, worlds, problems, params, PlanEventRequest(), nullptr, &kinds,
                         kernel);
}

namespace {

PlanBatchResult plan_batch_impl(Backend backend, const EsdfBatchView& worlds,
                                const std::vector<PlanProblem>& problems,
                                const PlannerParams& params, const PlanEventRequest& events,
                                std::vector<PlanEventLog>* logs,
                                const std::vector<PlannerKind>* kinds, PlanKernel kernel) {
  const auto start = std::chrono::steady_clock::now();
  validate_planner_params(params);
  if (kernel == PlanKernel::kWarp && backend != Backend::kCuda)
    throw std::invalid_argument("plan_batch: the warp kernel needs the cuda backend");
  if (kernel == PlanKernel::kLockstep && backend != Backend::kCpu)
    throw std::invalid_argument("plan_batch: the lockstep kernel needs the cpu backend");
  const bool warp =
      kernel == PlanKernel::kWarp || (kernel == PlanKernel::kAuto && backend == Backend::kCuda);
  validate_event_request(events, int64_t(problems.size()));
  if (logs) logs->clear();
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
  const int64_t n_slots = int64_t(events.problems.size());
  const uint64_t event_bytes =
      n_slots > 0 ? plan_events_bytes(events, params) + uint64_t(n) * sizeof(int32_t) : 0;
  require_memory(backend, plan_batch_bytes(n, params, "iterations", request) + event_bytes,
                 "iterations", request);
  Buffer<float> x(backend, cells), y(backend, cells), z(backend, cells), cost(backend, cells),
      near_d(backend, cells);
  Buffer<int32_t> parent(backend, cells), first_child(backend, cells), next_sibling(backend, cells),
      near_idx(backend, cells), goal_ids(backend, cells);
  Buffer<int32_t> grid_sorted, grid_node_cell, grid_cell_start;
  if (params.node_grid) {
    grid_sorted = Buffer<int32_t>(backend, cells);
    grid_node_cell = Buffer<int32_t>(backend, cells);
    grid_cell_start = Buffer<int32_t>(backend, n * (kNodeGridMaxCells + 1));
  }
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
              goal_ids.data(),
              near_idx.data(),
              near_d.data(),
              1,
              max_nodes,
              NodeGridView{grid_cell_start.data(), grid_sorted.data(), grid_node_cell.data()}};
  if (backend == Backend::kCuda && !warp) {  // node-major: a warp's envs read consecutive words
    tv.node_stride = n;
    tv.env_stride = 1;
  }
  // the event sink: empty (and nothing allocated) unless some problem logs
  const int32_t capacity = event_capacity(events, params);
  Buffer<int32_t> d_slot;
  Buffer<PlanEvent> d_events;
  Buffer<int64_t> d_produced;
  PlanEventSink sink;
  if (n_slots > 0) {
    std::vector<int32_t> slot(size_t(n), -1);
    for (int64_t s = 0; s < n_slots; ++s) slot[size_t(events.problems[size_t(s)])] = int32_t(s);
    d_slot = buffer_from_host(backend, slot);
    d_events = Buffer<PlanEvent>(backend, n_slots * int64_t(capacity));
    d_produced = Buffer<int64_t>(backend, n_slots);
    sink = PlanEventSink{d_slot.data(), d_events.data(), d_produced.data(), capacity};
  }
  Buffer<int32_t> d_variant;
  if (kinds) {
    std::vector<int32_t> v;
    for (PlannerKind k : *kinds) v.push_back(int32_t(k));
    d_variant = buffer_from_host(backend, v);
  }
  RrtBody body{worlds,
               d_problems.data(),
               params,
               tv,
               d_stats.data(),
               d_wp.data(),
               d_hist.data(),
               sink,
               kinds ? d_variant.data() : nullptr};
  detail::backend_synchronize(backend);
  const auto t0 = std::chrono::steady_clock::now();
  if (kernel == PlanKernel::kLockstep) {
    out.lockstep_collectives = detail::plan_lockstep_cpu(body, n);
  } else {
#if AEROBATCH_WITH_CUDA
    if (warp)
      detail::plan_warp_cuda(body, n);
    else
      parallel_for(backend, n, body);
#else
    (void)warp;
    parallel_for(backend, n, body);
#endif
  }
  detail::backend_synchronize(backend);
  const auto t1 = std::chrono::steady_clock::now();
  out.wall_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  out.before_ms = std::chrono::duration<double, std::milli>(t0 - start).count();

  // the stats first, then only the waypoints and history entries the runs wrote (a path is tens
  // of its max_waypoints slots: the whole slot arrays were most of a large batch's copy)
  const std::vector<PlanStats> stats = d_stats.to_host();
  std::vector<int64_t> wp_offset(static_cast<size_t>(n), 0), hist_offset(static_cast<size_t>(n), 0);
  int64_t n_wp = 0, n_hist = 0;
  for (int64_t e = 0; e < n; ++e) {
    wp_offset[size_t(e)] = n_wp;
    hist_offset[size_t(e)] = n_hist;
    n_wp += stats[size_t(e)].n_waypoints;
    n_hist += stats[size_t(e)].n_history;
  }
  Buffer<int64_t> d_wp_offset = buffer_from_host(backend, wp_offset),
                  d_hist_offset = buffer_from_host(backend, hist_offset);
  Buffer<Vec3> d_wp_packed(backend, n_wp);
  Buffer<HistoryEntry> d_hist_packed(backend, n_hist);
  parallel_for(backend, n,
               PackRunsBody{d_stats.data(), d_wp.data(), d_hist.data(), d_wp_offset.data(),
                            d_hist_offset.data(), params.max_waypoints, params.max_history,
                            d_wp_packed.data(), d_hist_packed.data()});
  const std::vector<Vec3> wp = d_wp_packed.to_host();
  const std::vector<HistoryEntry> hist = d_hist_packed.to_host();
  out.runs.resize(size_t(n));
  for (int64_t e = 0; e < n; ++e) {
    PlanResult& r = out.runs[size_t(e)];
    r.stats = stats[size_t(e)];
    const auto w0 = wp.begin() + wp_offset[size_t(e)];
    r.path.assign(w0, w0 + r.stats.n_waypoints);
    const auto h0 = hist.begin() + hist_offset[size_t(e)];
    r.history.assign(h0, h0 + r.stats.n_history);
  }
  if (n_slots > 0 && logs) {
    std::vector<int64_t> env_of_slot(events.problems.begin(), events.problems.end());
    Buffer<int64_t> d_env_of_slot = buffer_from_host(backend, env_of_slot);
    Buffer<Vec3> d_pos(backend, n_slots * max_nodes);
    Buffer<int32_t> d_parent(backend, n_slots * max_nodes);
    Buffer<float> d_cost(backend, n_slots * max_nodes);
    parallel_for(backend, n_slots * max_nodes,
                 TreeGatherBody{tv, d_env_of_slot.data(), d_stats.data(), max_nodes, d_pos.data(),
                                d_parent.data(), d_cost.data()});
    const std::vector<PlanEvent> records = d_events.to_host();
    const std::vector<int64_t> produced = d_produced.to_host();
    const std::vector<Vec3> pos = d_pos.to_host();
    const std::vector<int32_t> par = d_parent.to_host();
    const std::vector<float> cst = d_cost.to_host();
    logs->resize(size_t(n_slots));
    for (int64_t s = 0; s < n_slots; ++s) {
      PlanEventLog& log = (*logs)[size_t(s)];
      log.problem = env_of_slot[size_t(s)];
      log.capacity = capacity;
      log.produced = produced[size_t(s)];
      const int64_t kept = log.produced < capacity ? log.produced : capacity;
      const auto r0 = records.begin() + s * int64_t(capacity);
      log.events.assign(r0, r0 + kept);
      const int64_t nodes = out.runs[size_t(log.problem)].stats.nodes;
      const int64_t first = s * max_nodes;
      log.final_tree.position.assign(pos.begin() + first, pos.begin() + first + nodes);
      log.final_tree.parent.assign(par.begin() + first, par.begin() + first + nodes);
      log.final_tree.cost.assign(cst.begin() + first, cst.begin() + first + nodes);
    }
  }
  out.after_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
  return out;
}

}  // namespace

}  // namespace aerobatch
