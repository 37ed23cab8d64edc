// What a plan takes and gives, shared by the host API (planners/rrt.h) and the planner body
// (planners/rrt_kernel.h): the parameters, one problem, one run's counts, an anytime-history entry.
#pragma once

#include <cstdint>

#include "kernels/core/vec3.h"
#include "planners/edge_trace.h"

namespace aerobatch {

constexpr float kNoCost = 3.0e38f;  // the cost of "no solution" and of an unreached node

struct PlannerParams {
  int32_t iterations = 4000;
  float eta_m = 2.0f;  // steering step and the cap on the RRT* radius
  float goal_bias = 0.05f;
  float goal_tolerance_m = 1.0f;
  float robot_radius_m = 0.35f;
  float margin_m = 0.0f;  // clearance = robot radius + margin (0.13 m = 0.26 voxel at 0.5 m
                          // makes the checks sound against the voxel obstacle set)
  float gamma_scale = 1.1f;
  bool rewire = false;
  bool informed = false;
  bool stop_at_first = false;
  bool k_nearest = false;        // with rewire: the k(n) nearest nodes instead of the r(n) ball
  float k_scale = 1.1f;          // s in k(n) = ceil(s e (1 + 1/d) log n)
  int32_t max_waypoints = 1024;  // path output per env (longer paths keep the first ones)
  int32_t max_history = 256;     // anytime history per env (the last slot always holds the final)
  int32_t max_trace_steps = kEdgeDefaultMaxSteps;
  // prune the nearest and near-ball scans with a grid over the box (planners/node_grid.h):
  // speed only, every result is bitwise the same either way
  bool node_grid = true;
  // trace edges through the one-cell memo (kernels/trace/esdf_field.h CellMemoOf): speed only,
  // every result is bitwise the same either way (fewer loads a trace, a few more registers)
  bool cell_memo = false;
};

struct PlanProblem {
  Vec3 start_m, goal_m;
  Vec3 box_lo_m, box_hi_m;  // sampling box
  int32_t world = 0;        // env of the ESDF batch to plan in
  uint64_t seed = 0;
  uint64_t stream_index = 0;
  double mu_m3 = 0.0;  // free volume used by the radius (floored by the box volume)
};

struct PlanStats {
  uint8_t success = 0;
  uint8_t path_truncated = 0;
  uint8_t history_truncated = 0;
  float cost_m = 0.0f;
  int32_t iterations = 0;
  int32_t nodes = 0;
  int32_t rewires = 0;
  int32_t first_solution_iteration = -1;
  int32_t n_waypoints = 0;
  int32_t n_history = 0;
  int64_t edge_checks = 0;
  int64_t distance_queries = 0;
};

struct HistoryEntry {
  int32_t iteration;
  float cost_m;
};

}  // namespace aerobatch
