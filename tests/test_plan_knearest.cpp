// k-nearest RRT*: k(n) against the closed form, the selection against a brute-force k-nearest
// (ties to the lower index), paths free and costing their length, better than RRT in the empty
// map, and bitwise the same in any batch.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <utility>
#include <vector>

#include "envs/maps/named_maps.h"
#include "host/error.h"
#include "planners/lockstep_warp.h"
#include "planners/near_set.h"
#include "planners/plan_team.h"
#include "planners/rrt.h"
#include "planners/stats.h"
#include "tests/support/dense_edge_check.h"
#include "tests/support/plan_compare.h"

namespace aerobatch {
namespace {

using testing::expect_same_stats;

PlannerParams knn_params(PlannerKind kind, int32_t iters) {
  PlannerParams p = params_for(kind);
  p.iterations = iters;
  p.k_nearest = true;
  return p;
}

TEST(KNearest, KFollowsTheClosedForm) {
  // k(n) = ceil(s e (1 + 1/3) log n); det_log may differ from std::log in the last bits, so only
  // values within 1e-9 of an integer may round the other way
  for (double s : {1.1, 2.0, 17.6})
    for (int32_t n = 1; n <= 200000; n += (n < 1000 ? 1 : 997)) {
      const double v = s * std::exp(1.0) * (1.0 + 1.0 / 3.0) * std::log(double(n));
      const int32_t k = rrt_star_k(s, n);
      if (std::fabs(v - std::round(v)) < 1e-9) continue;
      ASSERT_EQ(k, int32_t(std::ceil(v))) << "s " << s << " n " << n;
    }
  EXPECT_EQ(rrt_star_k(1.1, 1), 0);
  EXPECT_EQ(rrt_star_k(1.1, 4001), 34);  // 1.1 * 3.6244 * 8.2943 = 33.07
}

// One thread, and (every third trial, with trees of up to 150 nodes: several chunks of 32
// past the first k) a warp emulated in lockstep whose lanes must all return the same.
TEST(KNearest, SelectionMatchesBruteForceWithTiesToTheLowerIndex) {
  std::mt19937 rng(20240607);
  int ties_seen = 0;
  LockstepWarp warp;
  for (int trial = 0; trial < 3000; ++trial) {
    const bool lockstep = trial % 3 == 2;
    const int32_t n = 1 + int32_t(rng() % (lockstep ? 150 : 60));
    const int32_t k = int32_t(rng() % uint32_t(n + 3));
    // strided storage as on the GPU (node-major) or the CPU (env-major): env 1 of 3
    const bool node_major = trial % 2 == 0;
    const int64_t envs = 3, env = 1;
    const int64_t ns = node_major ? envs : 1, base = node_major ? env : env * n;
    std::vector<float> x(size_t(envs * n)), y(x.size()), z(x.size()), d(x.size(), -1.0f);
    std::vector<int32_t> idx(x.size(), -7);
    // integer coordinates on a small grid: many equal distances
    auto coord = [&] { return float(int(rng() % 5)) * 0.5f; };
    for (int32_t i = 0; i < n; ++i) {
      x[size_t(base + i * ns)] = coord();
      y[size_t(base + i * ns)] = coord();
      z[size_t(base + i * ns)] = coord();
    }
    const Vec3 p = make_vec3(coord(), coord(), 0.25f * float(rng() % 3));
    float kth = -1.0f;
    int32_t got = -1;
    if (lockstep) {
      std::vector<int32_t> lane_got(32, -1);
      std::vector<float> lane_kth(32, -1.0f);
      warp.run(
          [&](const LockstepTeam& team) {
            const size_t l = size_t(team.lane());
            lane_got[l] = select_k_nearest(team, x.data(), y.data(), z.data(), base, ns, n, p, k,
                                           idx.data(), d.data(), &lane_kth[l]);
          },
          shuffled_lanes(uint64_t(trial)));
      for (size_t l = 1; l < 32; ++l) {
        ASSERT_EQ(lane_got[l], lane_got[0]) << "lane " << l;
        ASSERT_EQ(lane_kth[l], lane_kth[0]) << "lane " << l;
      }
      got = lane_got[0];
      kth = lane_kth[0];
    } else {
      got = select_k_nearest(SoloTeam{}, x.data(), y.data(), z.data(), base, ns, n, p, k,
                             idx.data(), d.data(), &kth);
    }
    // brute force: sort by (squared distance, index), keep k, report in index order
    std::vector<std::pair<float, int32_t>> all;
    for (int32_t i = 0; i < n; ++i) {
      const size_t o = size_t(base + i * ns);
      const float dx = x[o] - p.x, dy = y[o] - p.y, dz = z[o] - p.z;
      all.push_back({dx * dx + dy * dy + dz * dz, i});
    }
    std::sort(all.begin(), all.end());
    const int32_t want = std::min(k, n);
    ASSERT_EQ(got, want);
    if (want > 0 && want < n && all[size_t(want - 1)].first == all[size_t(want)].first) ++ties_seen;
    std::vector<int32_t> expect;
    for (int32_t i = 0; i < want; ++i) expect.push_back(all[size_t(i)].second);
    std::sort(expect.begin(), expect.end());
    for (int32_t s = 0; s < want; ++s) {
      ASSERT_EQ(idx[size_t(base + s * ns)], expect[size_t(s)])
          << "trial " << trial << " slot " << s;
      const size_t o = size_t(base + expect[size_t(s)] * ns);
      const float dx = x[o] - p.x, dy = y[o] - p.y, dz = z[o] - p.z;
      ASSERT_EQ(d[size_t(base + s * ns)], std::sqrt(dx * dx + dy * dy + dz * dz));
    }
    EXPECT_EQ(kth, want > 0 ? all[size_t(want - 1)].first : 0.0f);
    // nothing written outside this env's first `want` slots
    for (int64_t e = 0; e < envs; ++e)
      for (int32_t s = 0; s < n; ++s) {
        const size_t o = size_t(node_major ? e + s * ns : e * n + s);
        if (e == env && s < want) continue;  // the heap, too, used only these
        ASSERT_EQ(idx[o], -7) << "slot " << s << " of env " << e;
      }
  }
  EXPECT_GT(ties_seen, 100);  // the tie rule was exercised
}

TEST(KNearest, PathsAreFreeAndCostTheirLength) {
  for (NamedMap m : {NamedMap::kForestDense, NamedMap::kWindow}) {
    const MapWorld w = build_named_map(Backend::kCpu, m);
    const NamedMapSpec spec = named_map_spec(m);
    const std::vector<float> f = w.esdf.to_host();
    const testing::DenseGrid g{f.data(),      spec.shape.nx, spec.shape.ny,
                               spec.shape.nz, 0.5,           {0, 0, 0}};
    std::vector<PlanProblem> batch;
    for (int s = 0; s < 8; ++s) batch.push_back(problem_for_map(w, 6000 + s));
    for (PlannerKind k : {PlannerKind::kRrtStar, PlannerKind::kInformed}) {
      const PlanBatchResult r = plan_batch(Backend::kCpu, w.view(), batch, knn_params(k, 1000));
      int solved = 0;
      for (const PlanResult& run : r.runs) {
        SCOPED_TRACE(std::string(named_map_name(m)) + " " + planner_name(k));
        EXPECT_GT(run.stats.rewires, 0);
        if (!run.stats.success) continue;
        ++solved;
        std::vector<std::array<double, 3>> pts;
        for (const Vec3& q : run.path) pts.push_back({double(q.x), double(q.y), double(q.z)});
        EXPECT_EQ(run.path.front().x, spec.scenario.start_m.x);
        const Vec3 goal = spec.scenario.goal_m, e = run.path.back();
        EXPECT_LE(std::hypot(double(e.x - goal.x), double(e.y - goal.y), double(e.z - goal.z)),
                  1.0 + 1e-6);
        const double len = testing::polyline_length(pts);
        EXPECT_NEAR(double(run.stats.cost_m), len, 1e-4 * std::max(1.0, len));
        for (size_t i = 1; i < pts.size(); ++i)
          ASSERT_GE(testing::dense_min_along(g, pts[i - 1], pts[i]), 0.35 - 2e-5)
              << "segment " << i;
      }
      EXPECT_GE(solved, 7);
    }
  }
}

TEST(KNearest, BeatsRrtInTheEmptyMap) {
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kEmpty);
  std::vector<PlanProblem> batch;
  for (int s = 0; s < 10; ++s) batch.push_back(problem_for_map(w, 7000 + s));
  PlannerParams rrt = params_for(PlannerKind::kRrt);
  rrt.iterations = 1500;
  const PlanBatchResult a = plan_batch(Backend::kCpu, w.view(), batch, rrt);
  const PlanBatchResult b =
      plan_batch(Backend::kCpu, w.view(), batch, knn_params(PlannerKind::kRrtStar, 1500));
  std::vector<double> ca, cb;
  for (size_t i = 0; i < batch.size(); ++i) {
    ASSERT_TRUE(a.runs[i].stats.success && b.runs[i].stats.success);
    ca.push_back(double(a.runs[i].stats.cost_m));
    cb.push_back(double(b.runs[i].stats.cost_m));
  }
  const PairedDiff d = paired_diff(ca, cb);
  EXPECT_GT(d.diff.mean, 0.0);
  EXPECT_GT(d.t, 2.0) << "RRT - k-nearest RRT* " << d.diff.mean;
}

TEST(KNearest, BitwiseTheSameInAnyBatch) {
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kForestSparse);
  std::vector<PlanProblem> batch;
  for (int s = 0; s < 6; ++s) batch.push_back(problem_for_map(w, 8000 + s));
  const PlannerParams p = knn_params(PlannerKind::kInformed, 700);
  const PlanBatchResult r1 = plan_batch(Backend::kCpu, w.view(), batch, p);
  std::vector<PlanProblem> reversed(batch.rbegin(), batch.rend());
  const PlanBatchResult r2 = plan_batch(Backend::kCpu, w.view(), reversed, p);
  for (size_t e = 0; e < batch.size(); ++e) {
    const PlanBatchResult alone = plan_batch(Backend::kCpu, w.view(), {batch[e]}, p);
    for (const PlanResult* other : {&r2.runs[batch.size() - 1 - e], &alone.runs[0]}) {
      SCOPED_TRACE(e);
      expect_same_stats(r1.runs[e].stats, other->stats);
      ASSERT_EQ(r1.runs[e].path.size(), other->path.size());
      EXPECT_EQ(std::memcmp(r1.runs[e].path.data(), other->path.data(),
                            r1.runs[e].path.size() * sizeof(Vec3)),
                0);
    }
  }
  // the k-nearest near set is not the radius ball: the runs differ
  PlannerParams ball = p;
  ball.k_nearest = false;
  const PlanBatchResult r3 = plan_batch(Backend::kCpu, w.view(), batch, ball);
  EXPECT_NE(r3.runs[0].stats.edge_checks, r1.runs[0].stats.edge_checks);
}

TEST(KNearest, ScaleIsValidated) {
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kEmpty);
  PlannerParams p = knn_params(PlannerKind::kRrtStar, 10);
  for (float bad : {1.0f, 0.5f, 1001.0f, NAN}) {
    p.k_scale = bad;
    EXPECT_THROW(plan_batch(Backend::kCpu, w.view(), {problem_for_map(w, 1)}, p), InputError);
  }
}

}  // namespace
}  // namespace aerobatch
