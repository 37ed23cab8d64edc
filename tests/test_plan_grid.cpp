// The node grid that prunes the planner's tree scans (planners/node_grid.h) against brute force:
// its visited set holds every node within reach of the query, once, and plans made with it are
// bit for bit the brute-force plans, event by event, on every map and planner, for step sizes that
// make the cells small, capped or wider than the box, and on the CUDA kernels where present.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "envs/maps/named_maps.h"
#include "host/error.h"
#include "kernels/core/sampling.h"
#include "planners/node_grid.h"
#include "planners/rrt.h"
#include "tests/support/backends.h"
#include "tests/support/plan_compare.h"

namespace aerobatch {
namespace {

struct Cloud {
  std::vector<float> x, y, z;
  float d2(int32_t i, Vec3 q) const {  // the planner's arithmetic (RrtBody::dist2)
    const float dx = x[size_t(i)] - q.x, dy = y[size_t(i)] - q.y, dz = z[size_t(i)] - q.z;
    return dx * dx + dy * dy + dz * dz;
  }
};

// Points uniform in the box, some on cell faces (lo + k h exactly), some a little outside the box.
Cloud make_cloud(std::mt19937_64& rng, Vec3 lo, Vec3 hi, const NodeGridGeom& g, int32_t n) {
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  Cloud c;
  for (int32_t i = 0; i < n; ++i) {
    Vec3 p = make_vec3(lo.x + u(rng) * (hi.x - lo.x), lo.y + u(rng) * (hi.y - lo.y),
                       lo.z + u(rng) * (hi.z - lo.z));
    if (i % 7 == 3) p.x = lo.x + float(int32_t(u(rng) * float(g.nx))) * g.h;
    if (i % 11 == 5) p.y = lo.y + float(int32_t(u(rng) * float(g.ny))) * g.h;
    if (i % 13 == 6) p.z = hi.z + 1.0e-4f;
    if (i % 17 == 8) p.x = lo.x - 1.0e-4f;
    c.x.push_back(p.x);
    c.y.push_back(p.y);
    c.z.push_back(p.z);
  }
  return c;
}

TEST(NodeGrid, VisitsEveryNodeWithinReachOnceAndKeepsCellsInIndexOrder) {
  std::mt19937_64 rng(7);
  struct Box {
    Vec3 lo, hi;
    float eta;
  };
  const Box boxes[] = {
      {{0, 0, 0}, {39.5f, 39.5f, 11.5f}, 2.0f},     // the prototype's maps
      {{-3, 5, 1}, {17, 12.25f, 1}, 0.7f},          // flat: one cell high
      {{0, 0, 0}, {100, 80, 60}, 0.2f},             // cells grown to fit kNodeGridMaxCells
      {{1, 1, 1}, {4, 3, 2}, 10.0f},                // one cell wider than the box
      {{-1000, 200, -50}, {-900, 260, -10}, 1.5f},  // far from the origin
  };
  SoloTeam team;
  for (const Box& b : boxes) {
    const NodeGridGeom g = node_grid_geom(b.lo, b.hi, b.eta);
    ASSERT_TRUE(g.usable);
    ASSERT_LE(g.cells(), kNodeGridMaxCells);
    ASSERT_GT(g.h - g.slack, b.eta);
    for (int32_t n : {1, 40, 700}) {
      SCOPED_TRACE("box eta " + std::to_string(b.eta) + " n " + std::to_string(n));
      const Cloud c = make_cloud(rng, b.lo, b.hi, g, n);
      const int32_t n_indexed = n - n / 5;  // the last fifth not yet indexed
      std::vector<int32_t> cell_start(kNodeGridMaxCells + 1, -7), sorted(size_t(n), -7);
      std::vector<int32_t> node_cell(size_t(n), -7), rank_scratch(size_t(n), -7);
      for (int32_t i = 0; i < n; ++i)
        node_cell[size_t(i)] =
            node_grid_cell(g, make_vec3(c.x[size_t(i)], c.y[size_t(i)], c.z[size_t(i)]));
      const NodeGridView v{cell_start.data(), sorted.data(), node_cell.data()};
      node_grid_rebuild(team, v, g, 0, 0, 1, n_indexed, rank_scratch.data());
      EXPECT_EQ(cell_start[0], 0);
      EXPECT_EQ(cell_start[size_t(g.cells())], n_indexed);
      for (int32_t cell = 0; cell < g.cells(); ++cell)
        for (int32_t s = cell_start[size_t(cell)]; s < cell_start[size_t(cell) + 1]; ++s) {
          EXPECT_EQ(node_cell[size_t(sorted[size_t(s)])], cell);
          if (s > cell_start[size_t(cell)]) {
            EXPECT_LT(sorted[size_t(s) - 1], sorted[size_t(s)]);
          }
        }
      std::uniform_real_distribution<float> u(-0.1f, 1.1f);
      for (int q_i = 0; q_i < 300; ++q_i) {
        const Vec3 q =
            make_vec3(b.lo.x + u(rng) * (b.hi.x - b.lo.x), b.lo.y + u(rng) * (b.hi.y - b.lo.y),
                      b.lo.z + u(rng) * (b.hi.z - b.lo.z));
        std::vector<int32_t> seen(size_t(n), 0);
        // rings 0..1 (and the unindexed nodes), then ring 2, as the planner asks for them
        for (int32_t ring = 1; ring <= 2; ++ring) {
          node_grid_visit(
              team, v, g, 0, 0, 1, n_indexed, n, q, ring == 1 ? -1 : 1, ring, 3.0e38f,
              [&](int32_t i) { return c.d2(i, q); },
              [&](int32_t i, float d2) {
                if (i >= n) return;
                ++seen[size_t(i)];
                EXPECT_EQ(d2, c.d2(i, q));
              });
          const float reach = node_grid_reach(g, q, ring);
          for (int32_t i = 0; i < n; ++i) {
            EXPECT_LE(seen[size_t(i)], 1) << "node " << i;
            if (i >= n_indexed) {
              EXPECT_EQ(seen[size_t(i)], 1) << "unindexed node " << i;
            }
            // the guarantee the planner relies on, in the planner's own float arithmetic
            if (!seen[size_t(i)]) {
              EXPECT_GT(sampling_detail::sqrt_rn(c.d2(i, q)), reach) << "node " << i;
            }
          }
          EXPECT_GT(reach, float(ring) * b.eta - g.slack);  // a ball of radius eta always fits
        }
      }
    }
  }
}

TEST(NodeGrid, BoxesOfNonFiniteOrHugeExtentKeepTheBruteForceScans) {
  const float inf = INFINITY, nan = NAN;
  EXPECT_FALSE(node_grid_geom({0, 0, 0}, {inf, 1, 1}, 2.0f).usable);
  EXPECT_FALSE(node_grid_geom({nan, 0, 0}, {1, 1, 1}, 2.0f).usable);
  EXPECT_FALSE(node_grid_geom({-1e9f, 0, 0}, {1e9f, 1, 1}, 2.0f).usable);
  EXPECT_FALSE(node_grid_geom({0, 0, 0}, {1, 1, 1}, inf).usable);
  const NodeGridGeom g = node_grid_geom({0, 0, 0}, {1e6f, 1e6f, 10}, 0.01f);  // cells grown
  EXPECT_TRUE(g.usable);
  EXPECT_LE(g.cells(), kNodeGridMaxCells);
}

// grid on and off, event by event
void expect_same_logged_plans(const MapWorld& w, const std::vector<PlanProblem>& problems,
                              PlannerParams p, const std::string& what) {
  PlannerParams brute = p;
  p.node_grid = true;
  brute.node_grid = false;
  testing::expect_same_logged_plans(w, problems, p, brute, what);
}

TEST(NodeGrid, PlansAreTheBruteForcePlansEventByEvent) {
  for (NamedMap m : all_named_maps()) {
    const MapWorld w = build_named_map(Backend::kCpu, m);
    std::vector<PlanProblem> problems;
    for (int s = 0; s < 3; ++s) problems.push_back(problem_for_map(w, 6000 + s));
    for (PlannerKind k : {PlannerKind::kRrt, PlannerKind::kRrtStar, PlannerKind::kInformed}) {
      PlannerParams p = params_for(k);
      p.iterations = 1200;
      expect_same_logged_plans(w, problems, p,
                               std::string(named_map_name(m)) + " " + planner_name(k));
    }
  }
}

TEST(NodeGrid, PlansAreTheBruteForcePlansForOtherStepsAndNearSets) {
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kForestSparse);
  std::vector<PlanProblem> problems;
  for (int s = 0; s < 2; ++s) problems.push_back(problem_for_map(w, 7000 + s));
  struct Variant {
    float eta_m;
    bool k_nearest;
    float tolerance_m;
    const char* what;
  };
  // eta 0.4: small cells, x_rand mostly steered; 6 and 30: balls of hundreds of nodes (the
  // warp's sort falls back) and cells as wide as the box; k-nearest; the root in the goal
  const Variant variants[] = {{0.4f, false, 1.0f, "eta 0.4"},
                              {6.0f, false, 1.0f, "eta 6"},
                              {30.0f, false, 1.0f, "eta 30"},
                              {2.0f, true, 1.0f, "k-nearest"},
                              {2.0f, false, 100.0f, "tolerance 100"}};
  for (const Variant& v : variants) {
    PlannerParams p = params_for(PlannerKind::kInformed);
    p.iterations = 900;
    p.eta_m = v.eta_m;
    p.k_nearest = v.k_nearest;
    p.goal_tolerance_m = v.tolerance_m;
    expect_same_logged_plans(w, problems, p, v.what);
  }
}

// The CUDA kernels with the grid (the default) against the CPU's brute force, for the same
// variants: the warp's radix-rank sort, ballot-compacted gathers and chunked near-set checks
// (NearChecks) included.
TEST(NodeGrid, CudaKernelsWithTheGridEqualCpuBruteForce) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA backend or device";
  const MapWorld cpu_world = build_named_map(Backend::kCpu, NamedMap::kForestSparse);
  const MapWorld gpu_world = build_named_map(Backend::kCuda, NamedMap::kForestSparse);
  std::vector<PlanProblem> problems;
  for (int s = 0; s < 37; ++s) problems.push_back(problem_for_map(cpu_world, 8000 + s));
  for (float eta : {0.4f, 2.0f, 6.0f, 30.0f}) {
    for (PlannerKind k : {PlannerKind::kRrt, PlannerKind::kRrtStar, PlannerKind::kInformed}) {
      PlannerParams p = params_for(k);
      p.iterations = 900;
      p.eta_m = eta;
      p.node_grid = false;
      const PlanBatchResult ref = plan_batch(Backend::kCpu, cpu_world.view(), problems, p);
      p.node_grid = true;
      // the thread kernel, the warp kernel in each of its launch-bound forms as a plan per warp
      // (and taking plans from a queue, the default, at 6 and 8 blocks an SM), and the warp
      // kernel with RRT*'s near-set edges checked one at a time (the default: a chunk of 32)
      for (const char* form : {"thread", "4", "3", "6", "8", "serial", "queue6", "queue8"}) {
        const std::string f = form;
        const bool warp = f != "thread";
        const bool queue = f.rfind("queue", 0) == 0 || f == "serial";
        const char* blocks = f == "serial" || f == "queue8" ? "8" : f == "queue6" ? "6" : form;
        if (warp) setenv("AEROBATCH_WARP_BLOCKS_PER_SM", blocks, 1);
        if (f == "serial") setenv("AEROBATCH_NEAR_CHECKS", "serial", 1);
        if (warp) setenv("AEROBATCH_WARP_QUEUE", queue ? "on" : "off", 1);
        const PlanBatchResult got = plan_batch(Backend::kCuda, gpu_world.view(), problems, p,
                                               warp ? PlanKernel::kWarp : PlanKernel::kThread);
        unsetenv("AEROBATCH_WARP_BLOCKS_PER_SM");
        unsetenv("AEROBATCH_NEAR_CHECKS");
        unsetenv("AEROBATCH_WARP_QUEUE");
        for (size_t e = 0; e < problems.size(); ++e) {
          SCOPED_TRACE(std::string(planner_name(k)) + " eta " + std::to_string(eta) + " form " +
                       form + " env " + std::to_string(e));
          testing::expect_same_run(got.runs[e], ref.runs[e]);
        }
      }
    }
  }
  setenv("AEROBATCH_WARP_BLOCKS_PER_SM", "7", 1);
  EXPECT_THROW(
      plan_batch(Backend::kCuda, gpu_world.view(), problems, PlannerParams(), PlanKernel::kWarp),
      InputError);
  unsetenv("AEROBATCH_WARP_BLOCKS_PER_SM");
  setenv("AEROBATCH_WARP_QUEUE", "yes", 1);
  EXPECT_THROW(
      plan_batch(Backend::kCuda, gpu_world.view(), problems, PlannerParams(), PlanKernel::kWarp),
      InputError);
  unsetenv("AEROBATCH_WARP_QUEUE");
  setenv("AEROBATCH_NEAR_CHECKS", "parallel", 1);
  EXPECT_THROW(
      plan_batch(Backend::kCuda, gpu_world.view(), problems, PlannerParams(), PlanKernel::kWarp),
      InputError);
  unsetenv("AEROBATCH_NEAR_CHECKS");
}

// The queue form with many more plans than the device holds warps (a few plans per warp, taken
// in reverse order as warps free up), the three planners mixed in one batch as the sweep mixes
// them: every run the CPU's, bit for bit.
TEST(NodeGrid, CudaWarpQueueTakesManyPlansPerWarp) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA backend or device";
  const MapWorld cpu_world = build_named_map(Backend::kCpu, NamedMap::kForestDense);
  const MapWorld gpu_world = build_named_map(Backend::kCuda, NamedMap::kForestDense);
  std::vector<PlanProblem> problems;
  std::vector<PlannerKind> kinds;
  const PlannerKind all[] = {PlannerKind::kRrt, PlannerKind::kRrtStar, PlannerKind::kInformed};
  for (int s = 0; s < 12000; ++s) {  // 3.8 plans a warp at 6 blocks of 4 warps on 132 SMs
    problems.push_back(problem_for_map(cpu_world, 20000 + s));
    kinds.push_back(all[s % 3]);
  }
  PlannerParams p;
  p.iterations = 150;
  const PlanBatchResult ref = plan_batch(Backend::kCpu, cpu_world.view(), problems, p, kinds);
  for (const char* blocks : {"6", "8"}) {
    setenv("AEROBATCH_WARP_BLOCKS_PER_SM", blocks, 1);
    setenv("AEROBATCH_WARP_QUEUE", "on", 1);
    const PlanBatchResult got =
        plan_batch(Backend::kCuda, gpu_world.view(), problems, p, kinds, PlanKernel::kWarp);
    unsetenv("AEROBATCH_WARP_BLOCKS_PER_SM");
    unsetenv("AEROBATCH_WARP_QUEUE");
    ASSERT_EQ(got.runs.size(), ref.runs.size());
    for (size_t e = 0; e < problems.size(); ++e) {
      SCOPED_TRACE(std::string("queue at ") + blocks + " blocks an SM, env " + std::to_string(e));
      testing::expect_same_run(got.runs[e], ref.runs[e]);
      if (::testing::Test::HasFailure()) return;  // one env's report is enough
    }
  }
}

}  // namespace
}  // namespace aerobatch
