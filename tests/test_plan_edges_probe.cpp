// Edge checks by rounds of probes (EdgeCheckParams::probe_points, planners/edge_probe.h): never
// "free" where dense sampling of the interpolant (1/64 voxel, double) finds the clearance
// violated, over random, grazing and thin-wall edges; a blocked edge's free length is a prefix
// that dense sampling finds free; verdicts, samples and prefixes do not depend on the endpoint
// order or the batch; the step budget holds; the CUDA lanes give the CPU's bits.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "envs/cell_bound.h"
#include "envs/maps/named_maps.h"
#include "host/error.h"
#include "planners/edge_check.h"
#include "planners/edge_probe.h"
#include "tests/support/backends.h"
#include "tests/support/dense_edge_check.h"
#include "tests/support/forest_edges.h"

namespace aerobatch {
namespace {

using testing::d3;
using testing::DenseGrid;
using testing::EdgeSet;
using testing::expect_sound;
using testing::forest_batch;
using testing::forest_edges;
using testing::kRoundingM;
using testing::view_of;
using testing::Worlds;

EdgeCheckParams probes(int32_t points, bool slope = false) {
  EdgeCheckParams p;
  p.probe_points = points;
  p.cell_slope = slope;
  return p;
}

float length_of(Vec3 a, Vec3 b) { return norm(b - a); }

// Every blocked edge's certified part is free under dense sampling: [a, a + free_length) where a
// is the canonical first endpoint, [a + free_length, b] where b is. Returns how many had a part
// longer than a millimetre.
int64_t expect_prefixes_free(const EdgeSet& e, const EdgeResults& r,
                             const std::vector<DenseGrid>& grids, double clearance) {
  int64_t checked = 0;
  for (size_t i = 0; i < e.a.size(); ++i) {
    if (r.free[i]) continue;
    const float len = length_of(e.a[i], e.b[i]);
    const bool a_first = !edge_trace_begin(e.a[i], e.b[i]).swapped;
    const float certified = a_first ? r.free_length_m[i] : len - r.free_length_m[i];
    if (!(certified > 1e-3f)) continue;
    ++checked;
    const Vec3 dir = (e.b[i] - e.a[i]) * (1.0f / len);
    // a hair short of the prefix's end: the end itself is where the obstacle may begin
    const Vec3 end = e.a[i] + dir * (r.free_length_m[i] + (a_first ? -1e-4f : 1e-4f));
    const double m = a_first
                         ? testing::dense_min_along(grids[size_t(e.env[i])], d3(e.a[i]), d3(end))
                         : testing::dense_min_along(grids[size_t(e.env[i])], d3(end), d3(e.b[i]));
    EXPECT_GE(m, clearance - kRoundingM) << "edge " << i << " prefix " << certified;
    if (m < clearance - kRoundingM) return checked;
  }
  return checked;
}

TEST(EdgeProbe, SoundWithFewerRoundsAndPrefixesFree) {
  const Backend b = Backend::kCpu;
  const Worlds w = forest_batch(b);
  const std::vector<DenseGrid> grids = testing::dense_grids(w);
  const EdgeSet e = forest_edges(80000, 29);
  const EdgeResults march = check_edges_host(b, view_of(w), e.a, e.b, e.env, {});
  for (const auto& [points, slope] :
       std::vector<std::pair<int32_t, bool>>{{2, false}, {3, false}, {2, true}, {3, true}}) {
    SCOPED_TRACE("probe_points " + std::to_string(points) + (slope ? ", cell slope" : ""));
    const EdgeCheckParams p = probes(points, slope);
    const EdgeResults r = check_edges_host(b, view_of(w), e.a, e.b, e.env, p);
    const int64_t free = expect_sound(e, r, grids, p.clearance_m());
    EXPECT_GT(free, 20000);
    const testing::VerdictComparison c = testing::compare_verdicts(r, march, 80000);
    EXPECT_GT(c.grazing_free, 1000);
    EXPECT_LE(c.differ, int64_t(e.a.size() / 1000));
    // a free edge's length is the whole edge; every count a whole number of rounds (or the one
    // sample of a point)
    for (size_t i = 0; i < e.a.size(); ++i) {
      if (r.free[i]) {
        EXPECT_EQ(r.free_length_m[i], length_of(e.a[i], e.b[i])) << i;
      }
      if (r.samples[i] != 1) {
        EXPECT_EQ(r.samples[i] % points, 0) << i;
      }
    }
    EXPECT_GT(expect_prefixes_free(e, r, grids, p.clearance_m()), 2000);
    std::printf(
        "  probes of %d%s: %.3f samples an edge against the march's %.3f; %lld verdicts "
        "differ\n",
        points, slope ? " with the cell slope" : "", double(c.samples) / double(e.a.size()),
        double(c.ref_samples) / double(e.a.size()), (long long)c.differ);
  }
}

TEST(EdgeProbe, SoundOnTheWindowsThinWall) {
  const Backend b = Backend::kCpu;
  const testing::WindowMap wm = testing::window_map(b);
  const MapWorld& w = wm.map;
  const std::vector<DenseGrid> grids = wm.grids();
  const EdgeSet e = testing::window_wall_edges(40000, 7);
  for (const int32_t points : {2, 3, -2})  // -2: 2 with the cell slope
    for (const float margin : {0.0f, 0.13f}) {
      EdgeCheckParams p = probes(points < 0 ? -points : points, points < 0);
      p.margin_m = margin;
      const EdgeResults r = check_edges_host(b, w.view(), e.a, e.b, e.env, p);
      const int64_t free = expect_sound(e, r, grids, p.clearance_m());
      EXPECT_GT(free, 100);
      EXPECT_LT(free, 39000);
      expect_prefixes_free(e, r, grids, p.clearance_m());
    }
}

TEST(EdgeProbe, DirectionIndependentAndBatchIndependent) {
  const Worlds w = forest_batch(Backend::kCpu);
  const EdgeSet e = forest_edges(20000, 31);
  for (const int32_t points : {2, 3, -2}) {  // -2: 2 with the cell slope
    const EdgeCheckParams p = probes(points < 0 ? -points : points, points < 0);
    const EdgeResults fwd = check_edges_host(Backend::kCpu, view_of(w), e.a, e.b, e.env, p);
    const EdgeResults rev = check_edges_host(Backend::kCpu, view_of(w), e.b, e.a, e.env, p);
    for (size_t i = 0; i < e.a.size(); ++i) {
      ASSERT_EQ(fwd.free[i], rev.free[i]) << i;
      ASSERT_EQ(fwd.samples[i], rev.samples[i]) << i;
      // the prefix's end is one physical point: the two free lengths add up to the length
      const float len = length_of(e.a[i], e.b[i]);
      if (!fwd.free[i]) {
        ASSERT_NEAR(fwd.free_length_m[i] + rev.free_length_m[i], len, 1e-5f) << i;
      }
    }
    EdgeCheckParams plain = p;  // without the memo: the same bits
    plain.cell_memo = false;
    const EdgeResults no_memo = check_edges_host(Backend::kCpu, view_of(w), e.a, e.b, e.env, plain);
    testing::expect_same_results(no_memo, fwd, "without the memo");
    for (size_t i = 0; i < e.a.size(); i += 499) {  // one edge alone: its answer in the batch
      const EdgeResults one =
          check_edges_host(Backend::kCpu, view_of(w), {e.a[i]}, {e.b[i]}, {e.env[i]}, p);
      EXPECT_EQ(one.free[0], fwd.free[i]);
      EXPECT_EQ(one.free_length_m[0], fwd.free_length_m[i]);
      EXPECT_EQ(one.samples[0], fwd.samples[i]);
    }
  }
}

// Resumed a round at a time (as the CUDA lanes run it): the same result as one run straight
// through, with and without the cell slope
template <class Field>
void expect_resumed_equal(const Field& f, Vec3 a, Vec3 b, size_t i) {
  const EdgeCheckResult whole = check_edge_probed<3>(f, a, b, 0.35f, 40);
  EdgeProbeTrace t = edge_probe_begin(a, b);
  int32_t calls = 0;
  while (!t.done && calls < 100) edge_probe_advance<3>(t, f, 0.35f, 40, 1 + calls++ % 2);
  ASSERT_TRUE(t.done) << i;
  EXPECT_EQ(t.result.free, whole.free) << i;
  EXPECT_EQ(t.result.free_length_m, whole.free_length_m) << i;
  EXPECT_EQ(t.result.samples, whole.samples) << i;
}

TEST(EdgeProbe, ResumedRoundsEqualOneRunStraightThrough) {
  const Worlds w = forest_batch(Backend::kCpu);
  const EdgeSet e = forest_edges(6000, 37);
  const EsdfBatchView v = view_of(w);
  for (size_t i = 0; i < e.a.size(); ++i) {
    const EsdfEnvField<> f = esdf_env_field(v, e.env[i]);
    expect_resumed_equal(f, e.a[i], e.b[i], i);
    expect_resumed_equal(with_cell_slope(f, v.resolution_m), e.a[i], e.b[i], i);
  }
}

TEST(EdgeProbe, StepBudgetHoldsAndBadParamsThrow) {
  const Backend b = Backend::kCpu;
  const MapWorld w = build_named_map(b, NamedMap::kWindow);
  // along the wall, 1 m in front of it: free, but each sample certifies about 0.65 m
  const Vec3 a = make_vec3(19, 1, 11), c = make_vec3(19, 12, 11);
  EdgeCheckParams p = probes(2);
  EXPECT_EQ(check_edges_host(b, w.view(), {a}, {c}, {0}, p).free[0], 1);
  p.max_steps = 5;  // two rounds of two: not enough for 11 m
  const EdgeResults r = check_edges_host(b, w.view(), {a}, {c}, {0}, p);
  EXPECT_EQ(r.free[0], 0);
  EXPECT_EQ(r.samples[0], 4);
  EXPECT_GT(r.free_length_m[0], 0.5f);  // what the two rounds certified
  for (const int32_t points : {-1, 1, 4}) {
    EXPECT_THROW(check_edges_host(b, w.view(), {a}, {c}, {0}, probes(points)), InputError)
        << points;
  }
  const CellBounds bounds(b, w.view(), 1.0f / 16.0f);
  EdgeCheckParams bad = probes(2);
  bad.bound = bounds.view();
  EXPECT_THROW(check_edges_host(b, w.view(), {a}, {c}, {0}, bad), InputError);
  bad = probes(2);
  bad.lane_blocks_per_sm = 6;
  EXPECT_THROW(check_edges_host(b, w.view(), {a}, {c}, {0}, bad), InputError);
}

TEST(EdgeProbe, CudaLanesEqualTheCpu) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
  const EdgeSet e = forest_edges(kLaneMinEdges + 12345, 41);
  const Worlds cpu = forest_batch(Backend::kCpu), gpu = forest_batch(Backend::kCuda);
  for (const int32_t points : {2, 3, -2, -3}) {  // negative: with the cell slope
    EdgeCheckParams p = probes(points < 0 ? -points : points, points < 0);
    const EdgeResults want = check_edges_host(Backend::kCpu, view_of(cpu), e.a, e.b, e.env, p);
    for (const int32_t steps : {0, 1, 2, 7, -1}) {
      p.lane_steps = steps < 0 ? 2 : steps;
      p.cell_memo = steps >= 0;  // -1: the lanes without the memo
      const EdgeResults r = check_edges_host(Backend::kCuda, view_of(gpu), e.a, e.b, e.env, p);
      const std::string what = "probe_points " + std::to_string(points) + ", lane_steps " +
                               std::to_string(steps) + (p.cell_memo ? "" : ", no memo");
      testing::expect_same_results(r, want, what);
    }
    p.lane_steps = 2;
    p.cell_memo = true;
    p.lane_partition = true;
    const EdgeResults part = check_edges_host(Backend::kCuda, view_of(gpu), e.a, e.b, e.env, p);
    testing::expect_same_results(part, want, "partitioned, probe_points " + std::to_string(points));
  }
  // every grid form the kernel fixes per launch: a resolution that is not a power of two, and
  // grids read as one voxel along x
  for (const testing::GridFormViews& f : testing::grid_form_views(view_of(cpu), view_of(gpu))) {
    const EdgeResults want = check_edges_host(Backend::kCpu, f.cpu, e.a, e.b, e.env, probes(2));
    const EdgeResults r = check_edges_host(Backend::kCuda, f.gpu, e.a, e.b, e.env, probes(2));
    testing::expect_same_results(r, want, f.name);
  }
}

}  // namespace
}  // namespace aerobatch
