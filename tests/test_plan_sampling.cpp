// The planners' sampling rules, read back from their event logs (planners/rrt_kernel.h, step 1):
// the goal is sampled only while the goal region holds no node, and Informed RRT*'s samples fall
// in the standard spheroid |x - start| + |x - goal| <= c_best once a solution exists.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "envs/maps/named_maps.h"
#include "planners/plan_events.h"
#include "planners/rrt.h"

namespace aerobatch {
namespace {

double dist(Vec3 a, Vec3 b) {
  const double dx = double(a.x) - b.x, dy = double(a.y) - b.y, dz = double(a.z) - b.z;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

bool same_point(Vec3 a, Vec3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

struct Logged {
  PlanResult run;
  PlanEventLog log;
};

std::vector<Logged> plan_logged(const MapWorld& w, PlannerKind kind, int32_t iterations,
                                int seeds) {
  PlannerParams p = params_for(kind);
  p.iterations = iterations;
  std::vector<PlanProblem> batch;
  PlanEventRequest req;
  for (int s = 0; s < seeds; ++s) {
    batch.push_back(problem_for_map(w, 7000 + uint64_t(s)));
    req.problems.push_back(s);
  }
  std::vector<PlanEventLog> logs;
  const PlanBatchResult r = plan_batch(Backend::kCpu, w.view(), batch, p, req, &logs);
  std::vector<Logged> out;
  for (int s = 0; s < seeds; ++s) {
    EXPECT_TRUE(logs[size_t(s)].complete());
    out.push_back({r.runs[size_t(s)], logs[size_t(s)]});
  }
  return out;
}

// Before the goal region holds a node, goal samples land on the goal point (an unsteered goal
// sample adds a node there); after it, none does: no node and no duplicate sample on the goal
// point. In the empty map every other sample adds a node, so every iteration does.
TEST(PlanSampling, TheGoalIsSampledOnlyWhileTheGoalRegionIsEmpty) {
  const PlannerParams defaults;
  for (NamedMap m : {NamedMap::kEmpty, NamedMap::kWindow}) {
    const MapWorld w = build_named_map(Backend::kCpu, m);
    const Vec3 goal = w.spec.scenario.goal_m;
    int64_t goal_points_before = 0;
    for (PlannerKind kind : {PlannerKind::kRrt, PlannerKind::kRrtStar, PlannerKind::kInformed}) {
      for (const Logged& l : plan_logged(w, kind, 3000, 6)) {
        SCOPED_TRACE(std::string(named_map_name(m)) + " " + planner_name(kind));
        ASSERT_TRUE(l.run.stats.success);
        int32_t reached_at = -1;  // the iteration whose node first lay in the goal region
        for (const PlanEvent& ev : l.log.events) {
          const Vec3 x = make_vec3(ev.x, ev.y, ev.z);
          const bool on_goal = same_point(x, goal);
          if (ev.type == kEventNode || ev.type == kEventDuplicate) {
            if (reached_at >= 0 && ev.iteration > reached_at) {
              EXPECT_FALSE(on_goal) << "goal sample at iteration " << ev.iteration
                                    << " after the region was reached at " << reached_at;
            } else if (on_goal) {
              ++goal_points_before;
            }
          }
          if (ev.type == kEventNode && reached_at < 0 && dist(x, goal) <= defaults.goal_tolerance_m)
            reached_at = ev.iteration;
        }
        if (m == NamedMap::kEmpty) {
          EXPECT_EQ(l.run.stats.nodes, l.run.stats.iterations + 1);
        }
      }
    }
    EXPECT_GT(goal_points_before, 0) << named_map_name(m) << ": the goal bias never showed";
  }
}

// After the first solution (cost c >= c_min), an unsteered node is its sample: it lies in the
// spheroid of transverse diameter c as the cost stood when it was drawn. The superset of
// diameter c + tol (the rule before) put 4.5 % (empty) and 15 % (window) of them outside; a few
// may be plain box samples taken after 32 failed draws.
TEST(PlanSampling, InformedSamplesFallInTheStandardSpheroid) {
  const PlannerParams defaults;
  for (NamedMap m : {NamedMap::kEmpty, NamedMap::kWindow}) {
    const MapWorld w = build_named_map(Backend::kCpu, m);
    const Vec3 s = w.spec.scenario.start_m, g = w.spec.scenario.goal_m;
    const double c_min = dist(s, g);
    int64_t checked = 0, outside = 0;
    for (const Logged& l : plan_logged(w, PlannerKind::kInformed, 3000, 6)) {
      std::vector<Vec3> nodes;
      double best = INFINITY;  // as it stood before the event's iteration
      int32_t best_iteration = -1;
      double next_best = INFINITY;
      for (const PlanEvent& ev : l.log.events) {
        if (ev.iteration != best_iteration) {
          best = next_best;
          best_iteration = ev.iteration;
        }
        if (ev.type == kEventBest) next_best = ev.cost;
        if (ev.type != kEventNode) continue;
        const Vec3 x = make_vec3(ev.x, ev.y, ev.z);
        if (ev.node != int32_t(nodes.size()))
          ADD_FAILURE() << "node " << ev.node << " out of order";
        nodes.push_back(x);
        if (ev.aux < 0 || !(best >= c_min) || std::isinf(best)) continue;
        if (!(dist(x, nodes[size_t(ev.aux)]) < defaults.eta_m * (1.0 - 1e-4))) continue;  // steered
        ++checked;
        if (dist(x, s) + dist(x, g) > best + 1e-3) ++outside;
      }
    }
    SCOPED_TRACE(named_map_name(m));
    EXPECT_GT(checked, 2000);
    EXPECT_LE(double(outside), 0.005 * double(checked)) << outside << " of " << checked;
  }
}

}  // namespace
}  // namespace aerobatch
