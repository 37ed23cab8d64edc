// JSON of one planner run, shared by `aerobatch plan` and `aerobatch sweep`.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "host/error.h"
#include "planners/rrt.h"

namespace aerobatch::cli {

inline float parse_nonnegative_float(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const float v = std::strtof(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || !(v >= 0.0f))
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

}  // namespace aerobatch::cli
