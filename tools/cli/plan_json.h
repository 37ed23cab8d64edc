// JSON of one planner run, shared by `aerobatch plan` and `aerobatch sweep`.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "host/error.h"
#include "planners/rrt.h"

namespace aerobatch::cli {

inline float parse_nonnegative_float(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const float v = std::strtof(text.c_str(), &end);
  if (!number_text_starts_well(text) || end != text.c_str() + text.size() || !std::isfinite(v) ||
      !(v >= 0.0f))
    throw InputError(flag, quoted(text), "a finite number >= 0");
  return v;
}

inline nlohmann::json run_json(const std::string& map, const std::string& planner, uint64_t seed,
                               int32_t iters_budget, const PlanResult& r, double plan_ms) {
  nlohmann::json j;
  j["map"] = map;
  j["planner"] = planner;
  j["seed"] = seed;
  j["iters"] = iters_budget;
  j["success"] = bool(r.stats.success);
  j["cost"] = r.stats.success ? nlohmann::json(double(r.stats.cost_m)) : nlohmann::json(nullptr);
  nlohmann::json path = nlohmann::json::array();
  for (const Vec3& p : r.path) path.push_back({double(p.x), double(p.y), double(p.z)});
  j["path"] = path;
  j["path_truncated"] = bool(r.stats.path_truncated);
  j["iterations"] = r.stats.iterations;
  j["nodes"] = r.stats.nodes;
  j["rewires"] = r.stats.rewires;
  j["edge_checks"] = r.stats.edge_checks;
  j["distance_queries"] = r.stats.distance_queries;
  j["first_solution_iteration"] = r.stats.first_solution_iteration;
  nlohmann::json hist = nlohmann::json::array();
  for (const HistoryEntry& h : r.history) hist.push_back({h.iteration, double(h.cost_m)});
  j["history"] = hist;
  j["plan_ms"] = plan_ms;
  return j;
}

inline nlohmann::json vec3_json(Vec3 v) { return {double(v.x), double(v.y), double(v.z)}; }

// One record of an event log (README, "Event logs"): only the fields its type uses.
inline nlohmann::json plan_event_json(const PlanEvent& ev) {
  nlohmann::json j;
  j["type"] = plan_event_type_name(ev.type);
  j["iter"] = ev.iteration;
  switch (ev.type) {
    case kEventNode:
      j["node"] = ev.node;
      j["parent"] = ev.parent;
      j["nearest"] = ev.aux;
      j["pos"] = vec3_json(make_vec3(ev.x, ev.y, ev.z));
      j["cost"] = double(ev.cost);
      j["radius"] = double(ev.radius);
      j["n_near"] = ev.n_near;
      break;
    case kEventRewire:
      j["node"] = ev.node;
      j["old_parent"] = ev.aux;
      j["new_parent"] = ev.parent;
      j["cost"] = double(ev.cost);
      break;
    case kEventBest:
      j["node"] = ev.node;
      j["cost"] = double(ev.cost);
      break;
    default:  // blocked, duplicate
      j["nearest"] = ev.aux;
      j["pos"] = vec3_json(make_vec3(ev.x, ev.y, ev.z));
      break;
  }
  return j;
}

// The event log of one logged run: its problem, its outcome and its records in order.
inline nlohmann::json plan_event_log_json(const PlanProblem& pr, const PlanResult& r,
                                          const PlanEventLog& log) {
  nlohmann::json j;
  j["problem"] = log.problem;
  j["seed"] = pr.seed;
  j["start"] = vec3_json(pr.start_m);
  j["goal"] = vec3_json(pr.goal_m);
  j["box"] = {vec3_json(pr.box_lo_m), vec3_json(pr.box_hi_m)};
  j["success"] = bool(r.stats.success);
  j["cost"] = r.stats.success ? nlohmann::json(double(r.stats.cost_m)) : nlohmann::json(nullptr);
  j["iterations"] = r.stats.iterations;
  j["nodes"] = r.stats.nodes;
  j["rewires"] = r.stats.rewires;
  j["capacity"] = log.capacity;
  j["produced"] = log.produced;
  j["dropped"] = log.dropped();
  j["complete"] = log.complete();
  nlohmann::json ev = nlohmann::json::array();
  for (const PlanEvent& e : log.events) ev.push_back(plan_event_json(e));
  j["events"] = ev;
  // the final tree whatever the log kept: a replayer's check, and what a truncated log cannot give
  nlohmann::json parent = nlohmann::json::array(), cost = nlohmann::json::array(),
                 pos = nlohmann::json::array();
  for (size_t i = 0; i < log.final_tree.parent.size(); ++i) {
    parent.push_back(log.final_tree.parent[i]);
    cost.push_back(double(log.final_tree.cost[i]));
    pos.push_back(vec3_json(log.final_tree.position[i]));
  }
  j["final_tree"] = {{"parent", parent}, {"cost", cost}, {"pos", pos}};
  return j;
}

// The whole file: format, planner settings, then one log per logged run.
inline nlohmann::json plan_events_json(const std::string& map, const std::string& planner,
                                       const PlannerParams& params,
                                       const std::vector<PlanProblem>& problems,
                                       const PlanBatchResult& res,
                                       const std::vector<PlanEventLog>& logs) {
  nlohmann::json j;
  j["format"] = "aerobatch-plan-events";
  j["version"] = 1;
  j["map"] = map;
  j["planner"] = planner;
  j["iters"] = params.iterations;
  j["eta"] = double(params.eta_m);
  j["goal_tolerance"] = double(params.goal_tolerance_m);
  j["clearance"] = double(params.robot_radius_m + params.margin_m);
  j["k_nearest"] = params.rewire && params.k_nearest;
  nlohmann::json envs = nlohmann::json::array();
  for (const PlanEventLog& log : logs)
    envs.push_back(
        plan_event_log_json(problems[size_t(log.problem)], res.runs[size_t(log.problem)], log));
  j["envs"] = envs;
  return j;
}

}  // namespace aerobatch::cli
