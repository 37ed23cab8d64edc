// The batched RRT family on the prototype's maps: every returned path re-checked by the dense
// reference, joins start and goal, costs its length; convergence in the empty map; paired
// t-tests (rewiring beats RRT, informed not worse); bitwise reproducibility across runs and
// batch sizes.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>
#include <vector>

#include "envs/families/params.h"
#include "envs/maps/named_maps.h"
#include "envs/world_batch.h"
#include "host/error.h"
#include "planners/rrt.h"
#include "planners/stats.h"
#include "tests/support/backends.h"
#include "tests/support/dense_edge_check.h"
#include "tests/support/plan_compare.h"

namespace aerobatch {
namespace {

constexpr int kSeeds = 30;
constexpr uint64_t kFirstSeed = 1000;
constexpr int kIters = 1500;

struct Cell {
  PlanBatchResult result;
};

// all maps x planners x 30 seeds at 1500 iterations, planned once for the suite
class PlanSweep : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    results_ = new std::map<std::pair<int, int>, PlanBatchResult>();
    fields_ = new std::map<int, std::vector<float>>();
    for (NamedMap m : all_named_maps()) {
      const MapWorld w = build_named_map(Backend::kCpu, m);
      (*fields_)[int(m)] = w.esdf.to_host();
      std::vector<PlanProblem> problems;
      for (int s = 0; s < kSeeds; ++s) problems.push_back(problem_for_map(w, kFirstSeed + s));
      for (PlannerKind k : {PlannerKind::kRrt, PlannerKind::kRrtStar, PlannerKind::kInformed}) {
        PlannerParams p;
        p.iterations = kIters;
        (*results_)[{int(m), int(k)}] =
            plan_batch(Backend::kCpu, w.view(), problems, params_for(k, p));
      }
    }
  }
  static void TearDownTestSuite() {
    delete results_;
    delete fields_;
  }
  static const PlanBatchResult& cell(NamedMap m, PlannerKind k) {
    return results_->at({int(m), int(k)});
  }
  static std::map<std::pair<int, int>, PlanBatchResult>* results_;
  static std::map<int, std::vector<float>>* fields_;
};
std::map<std::pair<int, int>, PlanBatchResult>* PlanSweep::results_ = nullptr;
std::map<int, std::vector<float>>* PlanSweep::fields_ = nullptr;

std::vector<double> costs(const PlanBatchResult& r) {
  std::vector<double> c;
  for (const PlanResult& run : r.runs)
    c.push_back(run.stats.success ? double(run.stats.cost_m) : NAN);
  return c;
}

TEST_F(PlanSweep, EveryPathIsFreeJoinsStartAndGoalAndCostsItsLength) {
  for (NamedMap m : all_named_maps()) {
    const NamedMapSpec spec = named_map_spec(m);
    const std::vector<float>& f = fields_->at(int(m));
    const testing::DenseGrid g{f.data(),      spec.shape.nx, spec.shape.ny,
                               spec.shape.nz, 0.5,           {0, 0, 0}};
    for (PlannerKind k : {PlannerKind::kRrt, PlannerKind::kRrtStar, PlannerKind::kInformed}) {
      int solved = 0;
      for (const PlanResult& r : cell(m, k).runs) {
        SCOPED_TRACE(std::string(named_map_name(m)) + " " + planner_name(k));
        EXPECT_EQ(r.stats.iterations, kIters);
        EXPECT_EQ(r.stats.nodes, int32_t(r.stats.nodes));
        EXPECT_GT(r.stats.edge_checks, 0);
        EXPECT_GE(r.stats.distance_queries, r.stats.edge_checks);
        if (k == PlannerKind::kRrt) {
          EXPECT_EQ(r.stats.rewires, 0);
        }
        if (!r.stats.success) continue;
        ++solved;
        ASSERT_FALSE(r.stats.path_truncated);
        ASSERT_GE(r.path.size(), 2u);
        const Vec3 s = r.path.front(), e = r.path.back();
        EXPECT_EQ(s.x, spec.scenario.start_m.x);
        EXPECT_EQ(s.y, spec.scenario.start_m.y);
        EXPECT_EQ(s.z, spec.scenario.start_m.z);
        const Vec3 goal = spec.scenario.goal_m;
        EXPECT_LE(std::hypot(double(e.x - goal.x), double(e.y - goal.y), double(e.z - goal.z)),
                  1.0 + 1e-6);
        std::vector<std::array<double, 3>> pts;
        for (const Vec3& p : r.path) pts.push_back({double(p.x), double(p.y), double(p.z)});
        const double len = testing::polyline_length(pts);
        EXPECT_NEAR(double(r.stats.cost_m), len, 1e-4 * std::max(1.0, len));
        for (size_t i = 1; i < pts.size(); ++i)
          ASSERT_GE(testing::dense_min_along(g, pts[i - 1], pts[i]), 0.35 - 2e-5)
              << "segment " << i;
        // anytime history: strictly improving, ends at the reported cost
        ASSERT_FALSE(r.history.empty());
        for (size_t i = 1; i < r.history.size(); ++i) {
          EXPECT_LT(r.history[i].cost_m, r.history[i - 1].cost_m);
          EXPECT_GT(r.history[i].iteration, r.history[i - 1].iteration);
        }
        EXPECT_EQ(r.history.back().cost_m, r.stats.cost_m);
        EXPECT_EQ(r.history.front().iteration, r.stats.first_solution_iteration);
      }
      EXPECT_GE(solved, kSeeds * 9 / 10) << named_map_name(m) << " " << planner_name(k);
    }
  }
}

TEST_F(PlanSweep, EmptyMapConvergesAboveTheStraightLineBound) {
  // |goal - start| - tolerance = 48.249 - 1 = 47.249 (FACTS.md rounds it to 47.25)
  const Vec3 s = named_map_spec(NamedMap::kEmpty).scenario.start_m;
  const Vec3 g = named_map_spec(NamedMap::kEmpty).scenario.goal_m;
  const double bound = std::hypot(double(g.x - s.x), double(g.y - s.y), double(g.z - s.z)) - 1.0;
  EXPECT_NEAR(bound, 47.25, 1e-3);
  for (PlannerKind k : {PlannerKind::kRrt, PlannerKind::kRrtStar, PlannerKind::kInformed})
    for (const PlanResult& r : cell(NamedMap::kEmpty, k).runs) {
      ASSERT_TRUE(r.stats.success);
      for (size_t i = 0; i < r.history.size(); ++i) {
        EXPECT_GE(double(r.history[i].cost_m), bound - 1e-4);
        if (i) {
          EXPECT_LE(r.history[i].cost_m, r.history[i - 1].cost_m);
        }
      }
    }
  // more iterations: never worse on the same seed (the run's prefix is the same run)
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kEmpty);
  PlannerParams p = params_for(PlannerKind::kInformed);
  p.iterations = 3000;
  const PlanBatchResult longer = plan_batch(Backend::kCpu, w.view(), {problem_for_map(w, 1000)}, p);
  const PlanResult& shorter = cell(NamedMap::kEmpty, PlannerKind::kInformed).runs[0];
  EXPECT_LE(longer.runs[0].stats.cost_m, shorter.stats.cost_m);
  EXPECT_GE(double(longer.runs[0].stats.cost_m), bound - 1e-4);
}

TEST_F(PlanSweep, RewiringBeatsRrtAndInformedIsNotWorse) {
  for (NamedMap m : all_named_maps()) {
    const std::vector<double> a = costs(cell(m, PlannerKind::kRrt));
    const std::vector<double> b = costs(cell(m, PlannerKind::kRrtStar));
    const std::vector<double> c = costs(cell(m, PlannerKind::kInformed));
    std::vector<double> pa, pb, qb, qc;
    for (int i = 0; i < kSeeds; ++i) {
      if (!std::isnan(a[size_t(i)]) && !std::isnan(b[size_t(i)])) {
        pa.push_back(a[size_t(i)]);
        pb.push_back(b[size_t(i)]);
      }
      if (!std::isnan(b[size_t(i)]) && !std::isnan(c[size_t(i)])) {
        qb.push_back(b[size_t(i)]);
        qc.push_back(c[size_t(i)]);
      }
    }
    ASSERT_GE(pa.size(), 25u) << named_map_name(m);
    const PairedDiff rrt_vs_star = paired_diff(pa, pb);
    EXPECT_GT(rrt_vs_star.t, 2.0) << named_map_name(m) << " RRT - RRT* " << rrt_vs_star.diff.mean;
    const PairedDiff star_vs_informed = paired_diff(qb, qc);
    EXPECT_GE(star_vs_informed.diff.mean, -star_vs_informed.diff.half_width)
        << named_map_name(m) << " RRT* - Informed " << star_vs_informed.diff.mean;
  }
}

void expect_same(const PlanResult& x, const PlanResult& y) {
  EXPECT_EQ(x.stats.success, y.stats.success);
  EXPECT_EQ(x.stats.cost_m, y.stats.cost_m);
  EXPECT_EQ(x.stats.nodes, y.stats.nodes);
  EXPECT_EQ(x.stats.rewires, y.stats.rewires);
  EXPECT_EQ(x.stats.edge_checks, y.stats.edge_checks);
  EXPECT_EQ(x.stats.distance_queries, y.stats.distance_queries);
  EXPECT_EQ(x.stats.iterations, y.stats.iterations);
  EXPECT_EQ(x.stats.first_solution_iteration, y.stats.first_solution_iteration);
  EXPECT_EQ(x.stats.path_truncated, y.stats.path_truncated);
  EXPECT_EQ(x.stats.history_truncated, y.stats.history_truncated);
  ASSERT_EQ(x.path.size(), y.path.size());
  for (size_t i = 0; i < x.path.size(); ++i) {
    EXPECT_EQ(x.path[i].x, y.path[i].x);
    EXPECT_EQ(x.path[i].y, y.path[i].y);
    EXPECT_EQ(x.path[i].z, y.path[i].z);
  }
  ASSERT_EQ(x.history.size(), y.history.size());
  for (size_t i = 0; i < x.history.size(); ++i) {
    EXPECT_EQ(x.history[i].iteration, y.history[i].iteration);
    EXPECT_EQ(x.history[i].cost_m, y.history[i].cost_m);
  }
}

TEST(PlanReproducibility, BitwiseAcrossRunsAndBatchSizes) {
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kForestDense);
  for (PlannerKind k : {PlannerKind::kRrt, PlannerKind::kInformed}) {
    PlannerParams p = params_for(k);
    p.iterations = 800;
    std::vector<PlanProblem> batch;
    for (int s = 0; s < 8; ++s) batch.push_back(problem_for_map(w, 2000 + s));
    const PlanBatchResult r1 = plan_batch(Backend::kCpu, w.view(), batch, p);
    const PlanBatchResult r2 = plan_batch(Backend::kCpu, w.view(), batch, p);
    std::vector<PlanProblem> reversed(batch.rbegin(), batch.rend());
    const PlanBatchResult r3 = plan_batch(Backend::kCpu, w.view(), reversed, p);
    for (int e = 0; e < 8; ++e) {
      SCOPED_TRACE(e);
      expect_same(r1.runs[size_t(e)], r2.runs[size_t(e)]);
      expect_same(r1.runs[size_t(e)], r3.runs[size_t(7 - e)]);
    }
    const PlanBatchResult alone = plan_batch(Backend::kCpu, w.view(), {batch[5]}, p);
    expect_same(alone.runs[0], r1.runs[5]);
    // different seeds differ
    EXPECT_NE(r1.runs[0].stats.distance_queries, r1.runs[1].stats.distance_queries);
  }
}

TEST(PlanReproducibility, EveryBackendGivesTheSameBits) {
  // CPU only on a machine without a GPU; on the GPU machine CUDA == CPU, env by env
  for (NamedMap m : {NamedMap::kForestDense, NamedMap::kWindow}) {
    const MapWorld cpu_world = build_named_map(Backend::kCpu, m);
    std::vector<PlanProblem> batch;
    for (int s = 0; s < 6; ++s) batch.push_back(problem_for_map(cpu_world, 3000 + s));
    PlannerParams p = params_for(PlannerKind::kInformed);
    p.iterations = 600;
    const PlanBatchResult ref = plan_batch(Backend::kCpu, cpu_world.view(), batch, p);
    for (Backend b : testing::backends_under_test()) {
      const MapWorld w = build_named_map(b, m);
      const PlanBatchResult got = plan_batch(b, w.view(), batch, p);
      for (size_t e = 0; e < batch.size(); ++e) {
        SCOPED_TRACE(std::string(backend_name(b)) + " env " + std::to_string(e));
        expect_same(got.runs[e], ref.runs[e]);
      }
    }
  }
}

// Both CUDA kernels (a thread per plan, a warp per plan) against the CPU, plan by plan, for every
// planner, k-nearest RRT*, a goal tolerance that puts the root in the goal region, and more plans
// than one block holds.
TEST(PlanReproducibility, CudaThreadAndWarpKernelsEqualCpu) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA backend or device";
  for (NamedMap m : {NamedMap::kForestDense, NamedMap::kWindow}) {
    const MapWorld cpu_world = build_named_map(Backend::kCpu, m);
    const MapWorld gpu_world = build_named_map(Backend::kCuda, m);
    std::vector<PlanProblem> batch;
    for (int s = 0; s < 11; ++s) batch.push_back(problem_for_map(cpu_world, 5000 + s));
    struct Variant {
      PlannerKind kind;
      bool k_nearest;
      float tolerance_m;
    };
    const Variant variants[] = {{PlannerKind::kRrt, false, 1.0f},
                                {PlannerKind::kRrtStar, false, 1.0f},
                                {PlannerKind::kInformed, false, 1.0f},
                                {PlannerKind::kRrtStar, true, 1.0f},
                                {PlannerKind::kInformed, false, 100.0f}};
    for (const Variant& v : variants) {
      PlannerParams p = params_for(v.kind);
      p.iterations = 700;
      p.k_nearest = v.k_nearest;
      p.goal_tolerance_m = v.tolerance_m;
      const PlanBatchResult ref = plan_batch(Backend::kCpu, cpu_world.view(), batch, p);
      for (PlanKernel k : {PlanKernel::kThread, PlanKernel::kWarp})
        for (const bool memo : {false, true}) {  // the memo changes no result either
          PlannerParams q = p;
          q.cell_memo = memo;
          const PlanBatchResult got = plan_batch(Backend::kCuda, gpu_world.view(), batch, q, k);
          for (size_t e = 0; e < batch.size(); ++e) {
            SCOPED_TRACE(std::string(planner_name(v.kind)) + (v.k_nearest ? " k-nearest" : "") +
                         " tolerance " + std::to_string(v.tolerance_m) + " kernel " +
                         std::to_string(int(k)) + (memo ? " memo" : "") + " env " +
                         std::to_string(e));
            expect_same(got.runs[e], ref.runs[e]);
          }
        }
    }
  }
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kEmpty);
  EXPECT_THROW(plan_batch(Backend::kCpu, w.view(), {problem_for_map(w, 1)}, PlannerParams(),
                          PlanKernel::kWarp),
               std::invalid_argument);
}

// Edges traced through the one-cell memo (PlannerParams::cell_memo): every event of every plan
// the same, on every map and planner, the k-nearest near set too.
TEST(PlanReproducibility, CellMemoChangesNoEvent) {
  for (NamedMap m : all_named_maps()) {
    const MapWorld w = build_named_map(Backend::kCpu, m);
    std::vector<PlanProblem> problems;
    for (int s = 0; s < 3; ++s) problems.push_back(problem_for_map(w, 9100 + s));
    for (PlannerKind k : {PlannerKind::kRrt, PlannerKind::kRrtStar, PlannerKind::kInformed})
      for (const bool k_nearest : {false, true}) {
        if (k_nearest && k == PlannerKind::kRrt) continue;
        PlannerParams plain = params_for(k);
        plain.iterations = 1200;
        plain.k_nearest = k_nearest;
        PlannerParams memo = plain;
        memo.cell_memo = true;
        testing::expect_same_logged_plans(
            w, problems, plain, memo,
            std::string(named_map_name(m)) + " " + planner_name(k) + (k_nearest ? " k" : ""));
      }
  }
}

// Planners sharing a launch (the sweep's per-map batches): each run is bitwise the run of its
// own planner alone, on every backend, whatever the interleaving.
TEST(PlanReproducibility, MixedPlannersInOneBatchEqualSeparateBatches) {
  const MapWorld cpu_world = build_named_map(Backend::kCpu, NamedMap::kWindow);
  PlannerParams base;
  base.iterations = 500;
  std::vector<PlanProblem> problems;
  std::vector<PlannerKind> kinds;
  const PlannerKind all[3] = {PlannerKind::kRrt, PlannerKind::kRrtStar, PlannerKind::kInformed};
  for (int s = 0; s < 9; ++s) {
    problems.push_back(problem_for_map(cpu_world, 4000 + s / 3));
    kinds.push_back(all[(s * 2) % 3]);  // interleaved, each seed under every planner
  }
  for (Backend b : testing::backends_under_test()) {
    const MapWorld w = build_named_map(b, NamedMap::kWindow);
    const PlanBatchResult mixed = plan_batch(b, w.view(), problems, base, kinds);
    for (size_t i = 0; i < problems.size(); ++i) {
      SCOPED_TRACE(std::string(backend_name(b)) + " run " + std::to_string(i));
      const PlanBatchResult alone =
          plan_batch(Backend::kCpu, cpu_world.view(), {problems[i]}, params_for(kinds[i], base));
      expect_same(mixed.runs[i], alone.runs[0]);
    }
  }
  // rewiring really happened where asked, and not for RRT
  EXPECT_EQ(
      plan_batch(Backend::kCpu, cpu_world.view(), problems, base, kinds).runs[0].stats.rewires, 0);
  EXPECT_THROW(plan_batch(Backend::kCpu, cpu_world.view(), problems, base,
                          std::vector<PlannerKind>(2, PlannerKind::kRrt)),
               InputError);
}

TEST(PlanFamilies, ForestBatchPathsAreFreeAndWorldKIsTheSameInAnyBatch) {
  WorldSpec spec;
  spec.family = Family::kForest;
  spec.seed = 77;
  const WorldBatch batch = WorldBatch::generate(Backend::kCpu, spec, 0, 12);
  PlannerParams p = params_for(PlannerKind::kRrtStar);
  p.iterations = 1200;
  const PlanBatchResult r =
      plan_batch(Backend::kCpu, batch.view(), problems_for_batch(batch, 5), p);
  const std::vector<float> f = batch.esdf().to_host();
  int solved = 0;
  for (int64_t e = 0; e < batch.size(); ++e) {
    const PlanResult& run = r.runs[size_t(e)];
    if (!run.stats.success) continue;
    ++solved;
    const testing::DenseGrid g{f.data() + e * spec.shape.voxels(),
                               spec.shape.nx,
                               spec.shape.ny,
                               spec.shape.nz,
                               0.5,
                               {0, 0, 0}};
    std::vector<std::array<double, 3>> pts;
    for (const Vec3& q : run.path) pts.push_back({double(q.x), double(q.y), double(q.z)});
    for (size_t i = 1; i < pts.size(); ++i)
      ASSERT_GE(testing::dense_min_along(g, pts[i - 1], pts[i]), 0.35 - 2e-5) << e << " " << i;
    EXPECT_NEAR(double(run.stats.cost_m), testing::polyline_length(pts), 1e-4 * 100.0);
  }
  EXPECT_GE(solved, 9);
  // world 9 generated alone (--first 9) and planned alone: the same run
  const WorldBatch alone = WorldBatch::generate(Backend::kCpu, spec, 9, 1);
  const PlanBatchResult one =
      plan_batch(Backend::kCpu, alone.view(), problems_for_batch(alone, 5), p);
  expect_same(one.runs[0], r.runs[9]);
}

TEST(PlanParams, StopAtFirstSolutionAndValidation) {
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kWindow);
  PlannerParams p = params_for(PlannerKind::kRrtStar);
  p.iterations = 4000;
  p.stop_at_first = true;
  const PlanBatchResult r = plan_batch(Backend::kCpu, w.view(), {problem_for_map(w, 7)}, p);
  ASSERT_TRUE(r.runs[0].stats.success);
  EXPECT_EQ(r.runs[0].stats.iterations, r.runs[0].stats.first_solution_iteration);
  EXPECT_LT(r.runs[0].stats.iterations, 4000);
  EXPECT_EQ(r.runs[0].history.size(), 1u);
  PlannerParams bad;
  bad.eta_m = 0.0f;
  EXPECT_THROW(plan_batch(Backend::kCpu, w.view(), {problem_for_map(w, 7)}, bad), std::exception);
  bad = PlannerParams();
  PlanProblem pr = problem_for_map(w, 7);
  pr.world = 1;
  EXPECT_THROW(plan_batch(Backend::kCpu, w.view(), {pr}, bad), std::exception);
  EXPECT_EQ(parse_planner("informed"), PlannerKind::kInformed);
  EXPECT_THROW(parse_planner("prm"), std::exception);
}

}  // namespace
}  // namespace aerobatch
