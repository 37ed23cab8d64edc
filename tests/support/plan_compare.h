// Field-by-field equality of planner statistics, for the bitwise reproducibility tests.
#pragma once

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "envs/maps/named_maps.h"
#include "planners/plan_events.h"
#include "planners/rrt.h"

namespace aerobatch::testing {

// every field (memcmp would compare the struct's padding too); the cost bit for bit
inline void expect_same_stats(const PlanStats& a, const PlanStats& b) {
  EXPECT_EQ(a.success, b.success);
  EXPECT_EQ(a.path_truncated, b.path_truncated);
  EXPECT_EQ(a.history_truncated, b.history_truncated);
  EXPECT_EQ(std::memcmp(&a.cost_m, &b.cost_m, sizeof a.cost_m), 0) << a.cost_m << " " << b.cost_m;
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.nodes, b.nodes);
  EXPECT_EQ(a.rewires, b.rewires);
  EXPECT_EQ(a.first_solution_iteration, b.first_solution_iteration);
  EXPECT_EQ(a.n_waypoints, b.n_waypoints);
  EXPECT_EQ(a.n_history, b.n_history);
  EXPECT_EQ(a.edge_checks, b.edge_checks);
  EXPECT_EQ(a.distance_queries, b.distance_queries);
}

// stats, path and anytime history, bit for bit
inline void expect_same_run(const PlanResult& a, const PlanResult& b) {
  expect_same_stats(a.stats, b.stats);
  ASSERT_EQ(a.path.size(), b.path.size());
  EXPECT_EQ(std::memcmp(a.path.data(), b.path.data(), a.path.size() * sizeof(Vec3)), 0);
  ASSERT_EQ(a.history.size(), b.history.size());
  for (size_t i = 0; i < a.history.size(); ++i) {
    EXPECT_EQ(a.history[i].iteration, b.history[i].iteration);
    EXPECT_EQ(std::memcmp(&a.history[i].cost_m, &b.history[i].cost_m, sizeof(float)), 0);
  }
}

// The plans of `problems` in w on the CPU under params a and b, run by run and event by event
// (every node's parent, near-set size and cost, every rewire): for params that may change only
// how fast a plan runs.
inline void expect_same_logged_plans(const MapWorld& w, const std::vector<PlanProblem>& problems,
                                     const PlannerParams& a, const PlannerParams& b,
                                     const std::string& what) {
  PlanEventRequest req;
  for (size_t i = 0; i < problems.size(); ++i) req.problems.push_back(int64_t(i));
  req.capacity = 4 * (a.iterations + 1) + 64;
  std::vector<PlanEventLog> a_logs, b_logs;
  const PlanBatchResult ra = plan_batch(Backend::kCpu, w.view(), problems, a, req, &a_logs);
  const PlanBatchResult rb = plan_batch(Backend::kCpu, w.view(), problems, b, req, &b_logs);
  for (size_t e = 0; e < problems.size(); ++e) {
    SCOPED_TRACE(what + " run " + std::to_string(e));
    expect_same_run(ra.runs[e], rb.runs[e]);
    const PlanEventLog &x = a_logs[e], &y = b_logs[e];
    ASSERT_EQ(x.produced, y.produced);
    ASSERT_EQ(x.events.size(), y.events.size());
    ASSERT_LE(x.produced, int64_t(x.capacity));
    for (size_t k = 0; k < x.events.size(); ++k)
      ASSERT_EQ(std::memcmp(&x.events[k], &y.events[k], sizeof(PlanEvent)), 0) << "event " << k;
  }
}

}  // namespace aerobatch::testing
