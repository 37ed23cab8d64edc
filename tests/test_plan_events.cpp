// The planner's event log: logging changes no result (bitwise), replaying a complete log rebuilds
// the final tree (every parent and cost, bit for bit) and the best cost, record counts match the
// stats, a full buffer keeps an exact prefix and says how much it dropped, and a log is the same
// in any batch and on every backend.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "envs/maps/named_maps.h"
#include "host/error.h"
#include "planners/edge_check.h"
#include "planners/plan_events.h"
#include "planners/rrt.h"
#include "tests/support/backends.h"
#include "tests/support/plan_compare.h"

namespace aerobatch {
namespace {

using testing::expect_same_stats;

struct Variant {
  const char* name;
  PlannerKind kind;
  bool k_nearest;
};

const Variant kVariants[] = {{"rrt", PlannerKind::kRrt, false},
                             {"rrtstar", PlannerKind::kRrtStar, false},
                             {"informed", PlannerKind::kInformed, false},
                             {"rrtstar-k", PlannerKind::kRrtStar, true},
                             {"informed-k", PlannerKind::kInformed, true}};

PlannerParams params_of(const Variant& v, int32_t iters) {
  PlannerParams p = params_for(v.kind);
  p.iterations = iters;
  p.k_nearest = v.k_nearest;
  return p;
}

bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_same_run(const PlanResult& x, const PlanResult& y) {
  expect_same_stats(x.stats, y.stats);
  ASSERT_EQ(x.path.size(), y.path.size());
  for (size_t i = 0; i < x.path.size(); ++i) {
    EXPECT_TRUE(same_bits(x.path[i].x, y.path[i].x) && same_bits(x.path[i].y, y.path[i].y) &&
                same_bits(x.path[i].z, y.path[i].z))
        << "waypoint " << i;
  }
  ASSERT_EQ(x.history.size(), y.history.size());
  for (size_t i = 0; i < x.history.size(); ++i) {
    EXPECT_EQ(x.history[i].iteration, y.history[i].iteration);
    EXPECT_TRUE(same_bits(x.history[i].cost_m, y.history[i].cost_m));
  }
}

void expect_same_log(const PlanEventLog& a, const PlanEventLog& b) {
  EXPECT_EQ(a.produced, b.produced);
  ASSERT_EQ(a.events.size(), b.events.size());
  EXPECT_EQ(std::memcmp(a.events.data(), b.events.data(), a.events.size() * sizeof(PlanEvent)), 0);
}

float edge_cost(Vec3 a, Vec3 b) {
  const Vec3 d = a - b;
  return std::sqrt(dot(d, d));  // correctly rounded, as the planner's sqrt_rn
}

// The tree and counts a log describes, rebuilt from its records alone by the rules of
// planners/plan_events_kernel.h (descendants of a rewired node: cost(parent) + edge, in float).
struct Replay {
  std::vector<Vec3> pos;
  std::vector<int32_t> parent;
  std::vector<float> cost;
  std::vector<std::vector<int32_t>> children;
  int32_t best = -1;
  float best_cost = kNoCost;
  int64_t nodes = 0, rewires = 0, blocked = 0, duplicates = 0;
  std::vector<HistoryEntry> best_changes;
  int32_t last_iteration = 0;
  void apply(const PlanEvent& ev, const PlannerParams& params);
};

void Replay::apply(const PlanEvent& ev, const PlannerParams& params) {
  Replay& r = *this;
  EXPECT_GE(ev.iteration, last_iteration) << "records are in iteration order";
  last_iteration = ev.iteration;
  switch (ev.type) {
    case kEventNode: {
      const Vec3 p = make_vec3(ev.x, ev.y, ev.z);
      EXPECT_EQ(ev.node, int32_t(r.pos.size()));
      if (ev.node == 0) {
        EXPECT_EQ(ev.parent, -1);
        EXPECT_EQ(ev.cost, 0.0f);
      } else {
        EXPECT_TRUE(ev.parent >= 0 && ev.parent < ev.node);
        EXPECT_TRUE(
            same_bits(ev.cost, r.cost[size_t(ev.parent)] + edge_cost(p, r.pos[size_t(ev.parent)])))
            << "node " << ev.node;
        if (params.rewire && params.k_nearest) {
          const int32_t k = rrt_star_k(double(params.k_scale), ev.node + 1);
          EXPECT_EQ(ev.n_near, k < ev.node ? k : ev.node) << "node " << ev.node;
        }
        if (params.rewire && !params.k_nearest) {
          EXPECT_LE(ev.radius, params.eta_m);
        }
        if (!params.rewire) {
          EXPECT_EQ(ev.n_near, 0);
        }
        r.children[size_t(ev.parent)].push_back(ev.node);
      }
      r.pos.push_back(p);
      r.parent.push_back(ev.parent);
      r.cost.push_back(ev.cost);
      r.children.emplace_back();
      ++r.nodes;
      break;
    }
    case kEventRewire: {
      const size_t j = size_t(ev.node);
      EXPECT_EQ(r.parent[j], ev.aux) << "old parent of " << ev.node;
      EXPECT_TRUE(same_bits(
          ev.cost, r.cost[size_t(ev.parent)] + edge_cost(r.pos[j], r.pos[size_t(ev.parent)])));
      EXPECT_LT(ev.cost, r.cost[j]);
      auto& siblings = r.children[size_t(ev.aux)];
      for (size_t i = 0; i < siblings.size(); ++i)
        if (siblings[i] == ev.node) {
          siblings.erase(siblings.begin() + long(i));
          break;
        }
      r.children[size_t(ev.parent)].push_back(ev.node);
      r.parent[j] = ev.parent;
      r.cost[j] = ev.cost;
      std::vector<int32_t> stack(r.children[j].begin(), r.children[j].end());
      while (!stack.empty()) {
        const int32_t c = stack.back();
        stack.pop_back();
        const int32_t p = r.parent[size_t(c)];
        r.cost[size_t(c)] = r.cost[size_t(p)] + edge_cost(r.pos[size_t(c)], r.pos[size_t(p)]);
        for (int32_t g : r.children[size_t(c)]) stack.push_back(g);
      }
      ++r.rewires;
      break;
    }
    case kEventBest:
      EXPECT_TRUE(same_bits(ev.cost, r.cost[size_t(ev.node)])) << "best " << ev.node;
      EXPECT_LE(ev.cost, r.best_cost);
      r.best = ev.node;
      r.best_cost = ev.cost;
      if (r.best_changes.empty() || ev.cost < r.best_changes.back().cost_m)
        r.best_changes.push_back(HistoryEntry{ev.iteration, ev.cost});
      break;
    case kEventBlocked: ++r.blocked; break;
    case kEventDuplicate: ++r.duplicates; break;
    default: ADD_FAILURE() << "unknown record type " << ev.type;
  }
}

Replay replay(const PlanEventLog& log, const PlannerParams& params) {
  Replay r;
  for (const PlanEvent& ev : log.events) r.apply(ev, params);
  return r;
}

void expect_replay_matches(const PlanEventLog& log, const PlanResult& run,
                           const PlannerParams& params) {
  ASSERT_TRUE(log.complete());
  const Replay r = replay(log, params);
  const PlanStats& st = run.stats;
  EXPECT_EQ(r.nodes, st.nodes);
  EXPECT_EQ(r.rewires, st.rewires);
  EXPECT_EQ(r.nodes - 1 + r.blocked + r.duplicates, st.iterations);
  // the final tree, bit for bit
  const PlanTree& t = log.final_tree;
  ASSERT_EQ(int64_t(t.parent.size()), st.nodes);
  ASSERT_EQ(r.pos.size(), t.position.size());
  for (size_t i = 0; i < t.parent.size(); ++i) {
    ASSERT_EQ(r.parent[i], t.parent[i]) << "node " << i;
    ASSERT_TRUE(same_bits(r.cost[i], t.cost[i]))
        << "node " << i << ": " << r.cost[i] << " vs " << t.cost[i];
    ASSERT_TRUE(same_bits(r.pos[i].x, t.position[i].x) && same_bits(r.pos[i].y, t.position[i].y) &&
                same_bits(r.pos[i].z, t.position[i].z));
  }
  // the best cost and its anytime history
  EXPECT_EQ(r.best >= 0, bool(st.success));
  if (st.success) {
    EXPECT_TRUE(same_bits(r.best_cost, st.cost_m));
    // the final tree's path to the best node is the run's path
    std::vector<Vec3> path;
    for (int32_t i = r.best; i >= 0; i = t.parent[size_t(i)])
      path.insert(path.begin(), t.position[size_t(i)]);
    ASSERT_EQ(path.size(), run.path.size());
    for (size_t i = 0; i < path.size(); ++i) {
      EXPECT_TRUE(same_bits(path[i].x, run.path[i].x) && same_bits(path[i].y, run.path[i].y) &&
                  same_bits(path[i].z, run.path[i].z));
    }
  }
  ASSERT_EQ(r.best_changes.size(), run.history.size());
  for (size_t i = 0; i < run.history.size(); ++i) {
    EXPECT_EQ(r.best_changes[i].iteration, run.history[i].iteration);
    EXPECT_TRUE(same_bits(r.best_changes[i].cost_m, run.history[i].cost_m));
  }
}

TEST(PlanEvents, LoggingChangesNoResultAndReplayRebuildsTheTree) {
  for (NamedMap m : {NamedMap::kEmpty, NamedMap::kForestDense, NamedMap::kWindow}) {
    const MapWorld w = build_named_map(Backend::kCpu, m);
    std::vector<PlanProblem> batch;
    for (int s = 0; s < 5; ++s) batch.push_back(problem_for_map(w, 4000 + s));
    for (const Variant& v : kVariants) {
      SCOPED_TRACE(std::string(named_map_name(m)) + " " + v.name);
      const PlannerParams p = params_of(v, 500);
      const PlanBatchResult plain = plan_batch(Backend::kCpu, w.view(), batch, p);
      PlanEventRequest req;
      req.problems = {3, 0};
      std::vector<PlanEventLog> logs;
      const PlanBatchResult logged = plan_batch(Backend::kCpu, w.view(), batch, p, req, &logs);
      for (size_t e = 0; e < batch.size(); ++e) {
        SCOPED_TRACE(e);
        expect_same_run(plain.runs[e], logged.runs[e]);
      }
      ASSERT_EQ(logs.size(), 2u);
      EXPECT_EQ(logs[0].problem, 3);
      EXPECT_EQ(logs[1].problem, 0);
      for (const PlanEventLog& log : logs) {
        SCOPED_TRACE("problem " + std::to_string(log.problem));
        EXPECT_EQ(log.capacity, default_event_capacity(p));
        expect_replay_matches(log, logged.runs[size_t(log.problem)], p);
      }
    }
  }
}

// The squared distance as the planner computes it: float, in this order.
float planner_d2(Vec3 a, Vec3 b) {
  const float dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return dx * dx + dy * dy + dz * dz;
}

// Every RRT* iteration redone by brute force on the tree the log has built so far, with the edge
// checker as the only oracle: the near set (every node within the logged radius, or the logged
// number of nearest nodes, ties to the lower index), the parent (the free candidate of least cost
// through it, ties to the lower index; the nearest node if none is free), the rewires (near nodes
// in index order whose cost drops through the new node at their turn, where the edge is free),
// and the edges a planner checks when it checks no edge it can do without: the nearest one, the
// parent candidates by cost until the first free one, each rewire candidate at its turn. The
// planner's records and its edge-check count must be exactly these. (The count fails with the
// parent loop before, which took the candidates in index order.)
TEST(PlanEvents, ParentsRewiresAndEdgeChecksMatchABruteForceReplay) {
  for (NamedMap m : {NamedMap::kForestDense, NamedMap::kWindow}) {
    const MapWorld w = build_named_map(Backend::kCpu, m);
    const std::vector<PlanProblem> batch = {problem_for_map(w, 6100), problem_for_map(w, 6101)};
    for (const Variant& v : kVariants) {
      if (v.kind == PlannerKind::kRrt) continue;
      SCOPED_TRACE(std::string(named_map_name(m)) + " " + v.name);
      const PlannerParams p = params_of(v, 1000);
      EdgeCheckParams ep;
      ep.robot_radius_m = p.robot_radius_m;
      ep.margin_m = p.margin_m;
      ep.max_steps = p.max_trace_steps;
      const auto edge_free = [&](Vec3 a, Vec3 b) {
        return check_edges_host(Backend::kCpu, w.view(), {a}, {b}, {0}, ep).free[0] == 1;
      };
      PlanEventRequest req;
      req.problems = {0, 1};
      std::vector<PlanEventLog> logs;
      const PlanBatchResult res = plan_batch(Backend::kCpu, w.view(), batch, p, req, &logs);
      int64_t multi_candidate = 0;  // iterations with two or more parent candidates
      for (const PlanEventLog& log : logs) {
        SCOPED_TRACE("problem " + std::to_string(log.problem));
        ASSERT_TRUE(log.complete());
        const std::vector<PlanEvent>& evs = log.events;
        Replay r;
        int64_t checks = 0;
        for (size_t i = 0; i < evs.size();) {
          const PlanEvent& ev = evs[i];
          if (ev.type == kEventBlocked) ++checks;  // the nearest edge
          if (ev.type != kEventNode || ev.node == 0) {
            r.apply(ev, p);
            ++i;
            continue;
          }
          SCOPED_TRACE("node " + std::to_string(ev.node));
          const Vec3 x = make_vec3(ev.x, ev.y, ev.z);
          ++checks;  // the nearest edge, free
          const int32_t n = int32_t(r.pos.size());
          std::vector<float> d2(size_t(n), 0.0f);
          for (int32_t q = 0; q < n; ++q) d2[size_t(q)] = planner_d2(r.pos[size_t(q)], x);
          std::vector<int32_t> near;  // in index order
          if (v.k_nearest) {
            std::vector<int32_t> by_distance(static_cast<size_t>(n));
            for (int32_t q = 0; q < n; ++q) by_distance[size_t(q)] = q;
            std::stable_sort(by_distance.begin(), by_distance.end(),
                             [&](int32_t a, int32_t b) { return d2[size_t(a)] < d2[size_t(b)]; });
            near.assign(by_distance.begin(), by_distance.begin() + std::min(ev.n_near, n));
            std::sort(near.begin(), near.end());
          } else {
            for (int32_t q = 0; q < n; ++q)
              if (d2[size_t(q)] <= ev.radius * ev.radius) near.push_back(q);
          }
          ASSERT_EQ(int32_t(near.size()), ev.n_near);
          const int32_t nearest = ev.aux;
          const float c_nearest = r.cost[size_t(nearest)] + std::sqrt(d2[size_t(nearest)]);
          std::vector<std::pair<float, int32_t>> candidates;
          for (int32_t q : near) {
            const float c = r.cost[size_t(q)] + std::sqrt(d2[size_t(q)]);
            if (q != nearest && c < c_nearest) candidates.emplace_back(c, q);
          }
          std::sort(candidates.begin(), candidates.end());
          if (candidates.size() >= 2) ++multi_candidate;
          int32_t parent = nearest;
          float c_new = c_nearest;
          for (const auto& [c, q] : candidates) {
            ++checks;
            if (edge_free(r.pos[size_t(q)], x)) {
              parent = q;
              c_new = c;
              break;
            }
          }
          ASSERT_EQ(ev.parent, parent);
          ASSERT_TRUE(same_bits(ev.cost, c_new));
          r.apply(ev, p);
          ++i;
          for (int32_t q : near) {
            if (q == parent) continue;
            const float c = c_new + std::sqrt(d2[size_t(q)]);
            if (!(c < r.cost[size_t(q)])) continue;
            ++checks;
            if (!edge_free(x, r.pos[size_t(q)])) continue;
            ASSERT_LT(i, evs.size());
            const PlanEvent& rw = evs[i];
            ASSERT_EQ(rw.type, kEventRewire) << "no rewire of " << q;
            ASSERT_EQ(rw.node, q);
            ASSERT_EQ(rw.parent, ev.node);
            ASSERT_TRUE(same_bits(rw.cost, c));
            r.apply(rw, p);
            ++i;
          }
          ASSERT_FALSE(i < evs.size() && evs[i].type == kEventRewire)
              << "rewire of " << evs[i].node << " not expected";
        }
        EXPECT_EQ(checks, res.runs[size_t(log.problem)].stats.edge_checks);
      }
      EXPECT_GT(multi_candidate, 10) << "the parent order was hardly exercised";
    }
  }
}

TEST(PlanEvents, RewiresAndBestChangesAreExercised) {
  // the replay test means something only if rewires and several best changes happen
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kWindow);
  for (bool k : {false, true}) {
    SCOPED_TRACE(k ? "k-nearest" : "radius");
    PlannerParams p = params_for(PlannerKind::kInformed);
    p.iterations = 1500;
    p.k_nearest = k;
    PlanEventRequest req;
    req.problems = {0};
    std::vector<PlanEventLog> logs;
    const PlanBatchResult r =
        plan_batch(Backend::kCpu, w.view(), {problem_for_map(w, 1000)}, p, req, &logs);
    EXPECT_GT(r.runs[0].stats.rewires, 300);
    EXPECT_GE(r.runs[0].history.size(), 3u);
    expect_replay_matches(logs[0], r.runs[0], p);
  }
}

TEST(PlanEvents, AFullBufferKeepsAnExactPrefixAndCountsTheRest) {
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kWindow);
  const std::vector<PlanProblem> batch = {problem_for_map(w, 11), problem_for_map(w, 12)};
  const PlannerParams p = params_for(PlannerKind::kRrtStar, [] {
    PlannerParams q;
    q.iterations = 400;
    return q;
  }());
  PlanEventRequest full;
  full.problems = {1};
  std::vector<PlanEventLog> ref;
  plan_batch(Backend::kCpu, w.view(), batch, p, full, &ref);
  ASSERT_TRUE(ref[0].complete());
  PlanEventRequest small = full;
  small.capacity = 50;
  std::vector<PlanEventLog> logs;
  const PlanBatchResult r = plan_batch(Backend::kCpu, w.view(), batch, p, small, &logs);
  ASSERT_EQ(logs.size(), 1u);
  EXPECT_EQ(logs[0].capacity, 50);
  EXPECT_FALSE(logs[0].complete());
  EXPECT_EQ(logs[0].produced, ref[0].produced);
  EXPECT_EQ(logs[0].dropped(), ref[0].produced - 50);
  ASSERT_EQ(logs[0].events.size(), 50u);
  EXPECT_EQ(std::memcmp(logs[0].events.data(), ref[0].events.data(), 50 * sizeof(PlanEvent)), 0);
  // the final tree comes back whole however small the log
  EXPECT_EQ(int64_t(logs[0].final_tree.parent.size()), r.runs[1].stats.nodes);
  EXPECT_EQ(logs[0].final_tree.cost, ref[0].final_tree.cost);
}

TEST(PlanEvents, ALogIsTheSameInAnyBatchAndOnEveryBackend) {
  const MapWorld cpu_world = build_named_map(Backend::kCpu, NamedMap::kForestDense);
  std::vector<PlanProblem> batch;
  for (int s = 0; s < 6; ++s) batch.push_back(problem_for_map(cpu_world, 5000 + s));
  for (bool k : {false, true}) {
    PlannerParams p = params_for(PlannerKind::kInformed);
    p.iterations = 500;
    p.k_nearest = k;
    PlanEventRequest req;
    req.problems = {4};
    std::vector<PlanEventLog> ref;
    plan_batch(Backend::kCpu, cpu_world.view(), batch, p, req, &ref);
    PlanEventRequest alone_req;
    alone_req.problems = {0};
    std::vector<PlanEventLog> alone;
    plan_batch(Backend::kCpu, cpu_world.view(), {batch[4]}, p, alone_req, &alone);
    expect_same_log(alone[0], ref[0]);
    // CPU only on a machine without a GPU; on the GPU machine CUDA == CPU record by record
    for (Backend b : testing::backends_under_test()) {
      SCOPED_TRACE(backend_name(b));
      const MapWorld w = build_named_map(b, NamedMap::kForestDense);
      std::vector<PlanEventLog> got;
      plan_batch(b, w.view(), batch, p, req, &got);
      expect_same_log(got[0], ref[0]);
      EXPECT_EQ(got[0].final_tree.parent, ref[0].final_tree.parent);
      EXPECT_EQ(got[0].final_tree.cost, ref[0].final_tree.cost);
    }
  }
}

TEST(PlanEvents, BadRequestsAreRefused) {
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kEmpty);
  const std::vector<PlanProblem> batch = {problem_for_map(w, 1), problem_for_map(w, 2)};
  PlannerParams p;
  p.iterations = 50;
  std::vector<PlanEventLog> logs;
  for (const PlanEventRequest& bad :
       {PlanEventRequest{{2}, 0}, PlanEventRequest{{-1}, 0}, PlanEventRequest{{1, 1}, 0},
        PlanEventRequest{{0}, -5}, PlanEventRequest{{0}, kMaxEventCapacity + 1}})
    EXPECT_THROW(plan_batch(Backend::kCpu, w.view(), batch, p, bad, &logs), InputError);
  // no problem named: nothing logged
  const PlanBatchResult r =
      plan_batch(Backend::kCpu, w.view(), batch, p, PlanEventRequest{}, &logs);
  EXPECT_TRUE(logs.empty());
  EXPECT_EQ(r.runs.size(), 2u);
  EXPECT_STREQ(plan_event_type_name(kEventRewire), "rewire");
}

}  // namespace
}  // namespace aerobatch
