// Batched edge checks: never "free" where dense sampling of the interpolant (1/64 voxel, double,
// tests/support/dense_edge_check) finds the clearance violated, over >= 1e5 random, grazing and
// thin-wall edges, for the exact march, the march on the 8-bit cell bounds and the cell-slope
// stride; the verdict does not depend on the endpoint order; the batch does not matter; the
// traces' one-cell memo changes no bit; the bounded march agrees with the exact one on all but a
// few in 10^4 edges.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <utility>
#include <vector>

#include "envs/cell_bound.h"
#include "envs/corner_quads.h"
#include "envs/maps/named_maps.h"
#include "host/error.h"
#include "planners/edge_check.h"
#if AEROBATCH_WITH_CUDA
#include "planners/edge_region_order.h"
#endif
#include "planners/edge_trace.h"
#include "tests/support/backends.h"
#include "tests/support/dense_edge_check.h"
#include "tests/support/forest_edges.h"

namespace aerobatch {
namespace {

using testing::DenseGrid;

using testing::d3;
using testing::EdgeSet;
using testing::expect_sound;
using testing::forest_batch;
using testing::forest_edges;
using testing::kRoundingM;
using testing::view_of;
using testing::Worlds;

TEST(EdgeCheck, SoundOnForestsIncludingGrazing) {
  const Backend b = Backend::kCpu;
  const Worlds w = forest_batch(b);
  std::vector<DenseGrid> grids;
  for (const auto& h : w.host) grids.push_back(DenseGrid{h.data(), 80, 80, 24, 0.5, {0, 0, 0}});
  const EdgeSet e = forest_edges(80000, 99);
  ASSERT_GE(e.a.size(), 100000u);
  const CellBounds bounds(b, view_of(w), 1.0f / 16.0f);
  EdgeResults exact;
  for (bool bounded : {false, true}) {
    SCOPED_TRACE(bounded ? "bounded march" : "exact march");
    EdgeCheckParams p;
    if (bounded) p.bound = bounds.view();
    const EdgeResults r = check_edges_host(b, view_of(w), e.a, e.b, e.env, p);
    const int64_t free = expect_sound(e, r, grids, p.clearance_m());
    // the set is not trivial: both verdicts occur, also among the grazing edges
    EXPECT_GT(free, 20000);
    EXPECT_LT(free, int64_t(e.a.size()) - 10000);
    int64_t grazing_free = 0;
    for (size_t i = 80000; i < e.a.size(); ++i) grazing_free += r.free[i];
    EXPECT_GT(grazing_free, 1000);
    EXPECT_LT(grazing_free, int64_t(e.a.size()) - 80000 - 1000);
    if (!bounded) {
      exact = r;
      continue;
    }
    // the bound took strides, and fewer field samples were needed; verdicts differ only where a
    // sample lands elsewhere on a grazing edge
    int64_t strides = 0, samples = 0, exact_samples = 0, differ = 0;
    for (size_t i = 0; i < e.a.size(); ++i) {
      strides += r.bound_samples[i];
      samples += r.samples[i];
      exact_samples += exact.samples[i];
      differ += r.free[i] != exact.free[i];
    }
    EXPECT_GT(strides, int64_t(e.a.size()));
    EXPECT_LT(samples, exact_samples);
    EXPECT_LE(differ, int64_t(e.a.size() / 1000));
  }
}

TEST(EdgeCheck, SoundOnTheWindowsThinWall) {
  const Backend b = Backend::kCpu;
  const testing::WindowMap wm = testing::window_map(b);
  const MapWorld& w = wm.map;
  const std::vector<DenseGrid> grids = wm.grids();
  const EdgeSet e = testing::window_wall_edges(40000, 5);
  const CellBounds bounds(b, w.view(), 1.0f / 16.0f);
  // the exact march, the bounded one and the exact one with the cell-slope stride
  for (int form : {0, 1, 2})
    for (float margin : {0.0f, 0.13f}) {
      EdgeCheckParams p;
      p.margin_m = margin;
      if (form == 1) p.bound = bounds.view();
      p.cell_slope = form == 2;
      const EdgeResults r = check_edges_host(b, w.view(), e.a, e.b, e.env, p);
      const int64_t free = expect_sound(e, r, grids, p.clearance_m());
      EXPECT_GT(free, 100);
      EXPECT_LT(free, 39000);
    }
}

// The cell-slope stride (EdgeCheckParams::cell_slope): sound against dense sampling on random and
// grazing edges (the thin wall: SoundOnTheWindowsThinWall), with and without the memo (the same
// bits either way); fewer samples than the plain stride; verdicts the plain stride's on all but a
// few in 10^3; a function of the unordered pair.
TEST(EdgeCheck, CellSlopeSoundWithFewerSamples) {
  const Backend b = Backend::kCpu;
  const Worlds w = forest_batch(b);
  const std::vector<DenseGrid> grids = testing::dense_grids(w);
  const EdgeSet e = forest_edges(80000, 23);
  const EdgeResults plain = check_edges_host(b, view_of(w), e.a, e.b, e.env, {});
  EdgeResults first;
  for (const bool memo : {true, false}) {
    SCOPED_TRACE(memo ? "memo" : "no memo");
    EdgeCheckParams p;
    p.cell_slope = true;
    p.cell_memo = memo;
    const EdgeResults r = check_edges_host(b, view_of(w), e.a, e.b, e.env, p);
    const int64_t free = expect_sound(e, r, grids, p.clearance_m());
    EXPECT_GT(free, 20000);
    const testing::VerdictComparison c = testing::compare_verdicts(r, plain, 80000);
    EXPECT_GT(c.grazing_free, 1000);
    EXPECT_LE(c.differ, int64_t(e.a.size() / 1000));
    EXPECT_LT(double(c.samples), 0.8 * double(c.ref_samples));
    std::printf("  cell slope (%s): %.3f samples an edge against %.3f; %lld verdicts differ\n",
                memo ? "memo" : "no memo", double(c.samples) / double(e.a.size()),
                double(c.ref_samples) / double(e.a.size()), (long long)c.differ);
    if (memo) {
      first = r;
      continue;
    }
    EXPECT_EQ(r.free, first.free);
    EXPECT_EQ(r.free_length_m, first.free_length_m);
    EXPECT_EQ(r.samples, first.samples);
  }
  // the endpoints swapped: the same verdicts and samples, the free length from the other end
  EdgeCheckParams p;
  p.cell_slope = true;
  const EdgeResults back = check_edges_host(b, view_of(w), e.b, e.a, e.env, p);
  EXPECT_EQ(back.free, first.free);
  EXPECT_EQ(back.samples, first.samples);
  // only on the exact field
  EdgeCheckParams bad;
  bad.cell_slope = true;
  const CellBounds bounds(b, view_of(w), 1.0f / 16.0f);
  bad.bound = bounds.view();
  EXPECT_THROW(check_edges_host(b, view_of(w), e.a, e.b, e.env, bad), InputError);
  EdgeCheckParams budget;
  budget.cell_slope = true;
  budget.lane_blocks_per_sm = 6;
  EXPECT_THROW(check_edges_host(b, view_of(w), e.a, e.b, e.env, budget), InputError);
}

TEST(EdgeCheck, SoundWithMarginAgainstTheVoxelObstacles) {
  // margin 0.26 voxel: a free edge keeps robot radius from every occupied voxel cube
  const Backend b = Backend::kCpu;
  const MapWorld w = build_named_map(b, NamedMap::kForestDense);
  const std::vector<uint8_t> occ = named_map_occupancy(NamedMap::kForestDense);
  const EdgeSet all = forest_edges(6000, 17);
  EdgeSet e;
  for (size_t i = 0; i < all.a.size(); ++i)
    if (all.env[i] == 1) {
      e.a.push_back(all.a[i]);
      e.b.push_back(all.b[i]);
      e.env.push_back(0);
    }
  const CellBounds bounds(b, w.view(), 1.0f / 16.0f);
  for (bool bounded : {false, true}) {
    SCOPED_TRACE(bounded ? "bounded march" : "exact march");
    EdgeCheckParams p;
    p.margin_m = 0.13f;
    if (bounded) p.bound = bounds.view();
    const EdgeResults r = check_edges_host(b, w.view(), e.a, e.b, e.env, p);
    // occupied columns (the forest is full height): distance from a point to a voxel square in xy
    std::vector<std::array<int, 2>> cols;
    for (int j = 0; j < 80; ++j)
      for (int i = 0; i < 80; ++i)
        if (occ[size_t(j * 80 + i)]) cols.push_back({i, j});
    int64_t checked = 0;
    for (size_t k = 0; k < e.a.size(); ++k) {
      if (!r.free[k]) continue;
      const std::array<double, 3> a = d3(e.a[k]), bb = d3(e.b[k]);
      const double len = std::hypot(bb[0] - a[0], bb[1] - a[1], bb[2] - a[2]);
      const int n = std::max(1, int(std::ceil(len / 0.01)));
      double worst = 1e9;
      for (int s = 0; s <= n; ++s) {
        const double t = double(s) / n, x = a[0] + (bb[0] - a[0]) * t,
                     y = a[1] + (bb[1] - a[1]) * t;
        for (const auto& c : cols) {
          const double dx = std::max(0.0, std::fabs(x - c[0] * 0.5) - 0.25);
          const double dy = std::max(0.0, std::fabs(y - c[1] * 0.5) - 0.25);
          worst = std::min(worst, std::hypot(dx, dy));
        }
      }
      ASSERT_GE(worst, 0.35 - 0.01) << "edge " << k;  // 0.01 m: the sampling spacing
      if (++checked >= 1500) break;
    }
    EXPECT_GT(checked, 200);
  }
}

TEST(EdgeCheck, DirectionIndependentAndBatchIndependent) {
  const Backend b = Backend::kCpu;
  const Worlds w = forest_batch(b);
  const EdgeSet e = forest_edges(20000, 3);
  EdgeCheckParams p;
  const EdgeResults fwd = check_edges_host(b, view_of(w), e.a, e.b, e.env, p);
  const EdgeResults rev = check_edges_host(b, view_of(w), e.b, e.a, e.env, p);
  for (size_t i = 0; i < e.a.size(); ++i) {
    ASSERT_EQ(fwd.free[i], rev.free[i]) << i;
    ASSERT_EQ(fwd.samples[i], rev.samples[i]) << i;
    const float len = std::sqrt((e.b[i].x - e.a[i].x) * (e.b[i].x - e.a[i].x) +
                                (e.b[i].y - e.a[i].y) * (e.b[i].y - e.a[i].y) +
                                (e.b[i].z - e.a[i].z) * (e.b[i].z - e.a[i].z));
    // the blocking point is the same physical point: the two free lengths add up to the length
    if (!fwd.free[i]) {
      ASSERT_NEAR(fwd.free_length_m[i] + rev.free_length_m[i], len, 1e-4f) << i;
    } else {
      ASSERT_NEAR(fwd.free_length_m[i], len, 1e-4f);
    }
  }
  // one edge alone gives the same answer as in the batch
  for (size_t i = 0; i < e.a.size(); i += 997) {
    const EdgeResults one = check_edges_host(b, view_of(w), {e.a[i]}, {e.b[i]}, {e.env[i]}, p);
    EXPECT_EQ(one.free[0], fwd.free[i]);
    EXPECT_EQ(one.free_length_m[0], fwd.free_length_m[i]);
    EXPECT_EQ(one.samples[0], fwd.samples[i]);
  }
  // on every backend the same bits, with and without the one-cell memo
  EdgeCheckParams plain = p;
  plain.cell_memo = false;
  const CellBounds cpu_bounds(b, view_of(w), 1.0f / 16.0f);
  EdgeCheckParams bounded = p;
  bounded.bound = cpu_bounds.view();
  const EdgeResults bfwd = check_edges_host(b, view_of(w), e.a, e.b, e.env, bounded);
  const EdgeResults brev = check_edges_host(b, view_of(w), e.b, e.a, e.env, bounded);
  EXPECT_EQ(bfwd.free, brev.free);
  EXPECT_EQ(bfwd.samples, brev.samples);
  EXPECT_EQ(bfwd.bound_samples, brev.bound_samples);
  for (Backend other : testing::backends_under_test()) {
    const Worlds wo = forest_batch(other);
    for (const EdgeCheckParams& q : {p, plain}) {
      if (other == b && q.cell_memo) continue;
      const EdgeResults o = check_edges_host(other, view_of(wo), e.a, e.b, e.env, q);
      EXPECT_EQ(o.free, fwd.free);
      EXPECT_EQ(o.free_length_m, fwd.free_length_m);
      EXPECT_EQ(o.samples, fwd.samples);
    }
    if (other == b) continue;
    const CellBounds other_bounds(other, view_of(wo), 1.0f / 16.0f);
    EXPECT_EQ(other_bounds.codes().to_host(), cpu_bounds.codes().to_host());
    EdgeCheckParams q = bounded;
    q.bound = other_bounds.view();
    const EdgeResults o = check_edges_host(other, view_of(wo), e.a, e.b, e.env, q);
    EXPECT_EQ(o.free, bfwd.free);
    EXPECT_EQ(o.free_length_m, bfwd.free_length_m);
    EXPECT_EQ(o.samples, bfwd.samples);
    EXPECT_EQ(o.bound_samples, bfwd.bound_samples);
  }
}

// A trace advanced a few steps at a time (as the CUDA kernel's refilling lanes run it) takes the
// same samples at the same points as one run straight through: the same result, bit for bit, for
// every chunk size, on the exact field, through the memo, and on the bounded march; a step budget
// that runs out mid-chunk too. The memo's state carried from round to round and from edge to edge
// across worlds, as a lane carries it, changes no result either.
TEST(EdgeCheck, ResumedTracesEqualOneRunStraightThrough) {
  const Worlds w = forest_batch(Backend::kCpu);
  const EsdfBatchView v = view_of(w);
  const EdgeSet e = forest_edges(6000, 11);
  const CellBounds bounds(Backend::kCpu, v, 1.0f / 16.0f);
  const float clearance = EdgeCheckParams().clearance_m();
  const auto same = [](const EdgeCheckResult& x, const EdgeCheckResult& y) {
    return x.free == y.free && x.free_length_m == y.free_length_m && x.samples == y.samples &&
           x.bound_samples == y.bound_samples;
  };
  int64_t resumed = 0, budget_out = 0, worlds_changed = 0;
  CellMemo carried;  // one lane's, through every edge below
  for (size_t i = 0; i < e.a.size(); ++i) {
    worlds_changed += i > 0 && e.env[i] != e.env[i - 1];
    const EsdfEnvField<> f = esdf_env_field<>(v, e.env[i]);
    const EsdfBoundedField<> bf(f, bounds.view().env(e.env[i], v.shape), bounds.quantum_m());
    for (int32_t max_steps : {kEdgeDefaultMaxSteps, 9}) {
      const EdgeCheckResult ref = check_edge(f, e.a[i], e.b[i], clearance, max_steps);
      const EdgeCheckResult bref = check_edge(bf, e.a[i], e.b[i], clearance, max_steps, 0.2f);
      budget_out += max_steps == 9 && ref.samples == 9 && !ref.free;
      for (int32_t chunk = 1; chunk <= 7; chunk += 2) {
        EdgeTrace x = edge_trace_begin(e.a[i], e.b[i]);
        EdgeTrace m = x, bx = x, c = x;
        int32_t rounds = 0;
        while (!x.done) edge_trace_advance(x, f, clearance, max_steps, 0.0f, chunk), ++rounds;
        while (!m.done)
          edge_trace_advance(m, EsdfCellMemoField<>(f), clearance, max_steps, 0.0f, chunk);
        while (!bx.done) edge_trace_advance(bx, bf, clearance, max_steps, 0.2f, chunk);
        while (!c.done) {
          const EsdfCellMemoField<> cm(f, carried);
          edge_trace_advance(c, cm, clearance, max_steps, 0.0f, chunk);
          carried = cm.memo;
        }
        resumed += rounds > 1;
        ASSERT_TRUE(same(x.result, ref)) << "edge " << i << ", chunks of " << chunk;
        ASSERT_TRUE(same(m.result, ref)) << "edge " << i << ", memo, chunks of " << chunk;
        ASSERT_TRUE(same(bx.result, bref)) << "edge " << i << ", bounded, chunks of " << chunk;
        ASSERT_TRUE(same(c.result, ref)) << "edge " << i << ", carried memo, chunks of " << chunk;
      }
    }
  }
  EXPECT_GT(resumed, int64_t(e.a.size()));  // most edges really were resumed
  EXPECT_GT(budget_out, 0);                 // and some ran out of their 9 steps
  EXPECT_GT(worlds_changed, 1000);          // the carried memo crossed worlds, often
}

// The refilling lanes' region order (lane_region_voxels) is a copy of the batch, permuted so
// that it is sorted by world, then by the cube of voxels that holds the voxel nearest each first
// endpoint (clamped to the grid), computed here on the host from the rule alone; out-of-range
// envs go last. First endpoints include points outside the grid on every side and NaN (the first
// voxel).
TEST(EdgeCheck, CudaRegionOrderSortsByWorldAndRegion) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
#if AEROBATCH_WITH_CUDA
  const Worlds gpu = forest_batch(Backend::kCuda);
  const EsdfBatchView v = view_of(gpu);
  EdgeSet e = forest_edges(50000, 17);
  const float nan = std::nanf("");
  const std::vector<Vec3> odd = {make_vec3(-5.0f, 3.0f, 1.0f), make_vec3(100.0f, -7.0f, 2.0f),
                                 make_vec3(20.0f, 1e30f, -4.0f), make_vec3(nan, 12.0f, 3.0f),
                                 make_vec3(7.0f, nan, nan)};
  for (size_t k = 0; k < odd.size(); ++k) {
    e.a.push_back(odd[k]);
    e.b.push_back(make_vec3(1.0f, 1.0f, 1.0f));
    e.env.push_back(int32_t(k % 2));
  }
  e.env[3] = 7;  // out of range: last
  e.env[10] = -1;
  const int64_t n = int64_t(e.a.size());
  Buffer<Vec3> da = buffer_from_host(Backend::kCuda, e.a),
               db = buffer_from_host(Backend::kCuda, e.b);
  Buffer<int32_t> denv = buffer_from_host(Backend::kCuda, e.env);
  const EdgeBatchView edges{da.data(), db.data(), denv.data(), n};
  for (const int32_t side : {1, 6, 7, 4096}) {
    const detail::RegionOrderedEdges sorted = detail::order_edges_by_region_cuda(v, edges, side);
    const std::vector<int32_t> order = sorted.index.to_host(), env = sorted.env.to_host();
    const std::vector<Vec3> a = sorted.a.to_host(), b = sorted.b.to_host();
    ASSERT_EQ(int64_t(order.size()), n);
    // the rule in the device's float arithmetic (no contraction on either side), so that points
    // a rounding away from a voxel boundary fall on the same side
    const float inv_resolution = 1.0f / v.resolution_m;
    const auto voxel = [&](float p, float origin, int32_t count) {
      const float f = (p - origin) * inv_resolution + 0.5f;
      if (!(f >= 0.0f)) return int64_t(0);
      return f >= float(count - 1) ? int64_t(count - 1) : int64_t(f);
    };
    const int64_t rx = (v.shape.nx + side - 1) / side, ry = (v.shape.ny + side - 1) / side,
                  rz = (v.shape.nz + side - 1) / side;
    const auto key = [&](int64_t i) {
      const int32_t world = e.env[size_t(i)];
      if (world < 0 || world >= v.n_envs) return v.n_envs * rx * ry * rz;
      const Vec3 p = e.a[size_t(i)];
      return ((int64_t(world) * rz + voxel(p.z, v.origin_m.z, v.shape.nz) / side) * ry +
              voxel(p.y, v.origin_m.y, v.shape.ny) / side) *
                 rx +
             voxel(p.x, v.origin_m.x, v.shape.nx) / side;
    };
    std::vector<char> seen(size_t(n), 0);
    int64_t prev = -1;
    for (int64_t k = 0; k < n; ++k) {
      const int32_t i = order[size_t(k)];
      ASSERT_TRUE(i >= 0 && i < n) << "side " << side << ", position " << k;
      ASSERT_FALSE(seen[size_t(i)]) << "side " << side << ": edge " << i << " twice";
      seen[size_t(i)] = 1;
      const auto same_point = [](Vec3 x, Vec3 y) {  // bit for bit, NaN included
        return std::memcmp(&x, &y, sizeof(Vec3)) == 0;
      };
      ASSERT_TRUE(same_point(a[size_t(k)], e.a[size_t(i)]) &&
                  same_point(b[size_t(k)], e.b[size_t(i)]) && env[size_t(k)] == e.env[size_t(i)])
          << "side " << side << ", position " << k << ": not a copy of edge " << i;
      ASSERT_GE(key(i), prev) << "side " << side << ", position " << k;
      prev = key(i);
    }
    for (int64_t k = n - 2; k < n; ++k) {
      const int32_t world = e.env[size_t(order[size_t(k)])];
      EXPECT_TRUE(world < 0 || world >= v.n_envs) << "side " << side << ", position " << k;
    }
  }
#endif
}

// On CUDA, batches of kLaneMinEdges or more run on lanes that refill (planners/
// edge_check_lanes.cu): for every round length, and with a thread per edge, on the exact and the
// bounded march, the CPU's results bit for bit.
TEST(EdgeCheck, CudaRefillingLanesEqualTheCpu) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
  const EdgeSet e = forest_edges(kLaneMinEdges + 12345, 5);
  const Worlds cpu = forest_batch(Backend::kCpu), gpu = forest_batch(Backend::kCuda);
  const CellBounds cpu_bounds(Backend::kCpu, view_of(cpu), 1.0f / 16.0f);
  const CellBounds gpu_bounds(Backend::kCuda, view_of(gpu), 1.0f / 16.0f);
  for (const bool bounded : {false, true}) {
    EdgeCheckParams p;
    if (bounded) p.bound = cpu_bounds.view();
    const EdgeResults ref = check_edges_host(Backend::kCpu, view_of(cpu), e.a, e.b, e.env, p);
    if (bounded) p.bound = gpu_bounds.view();
    for (const int32_t steps : {0, 1, 2, 7, 64}) {
      p.lane_steps = steps;
      const EdgeResults r = check_edges_host(Backend::kCuda, view_of(gpu), e.a, e.b, e.env, p);
      const std::string what =
          std::string(bounded ? "bounded" : "exact") + ", lane_steps " + std::to_string(steps);
      EXPECT_EQ(r.free, ref.free) << what;
      EXPECT_EQ(r.free_length_m, ref.free_length_m) << what;
      EXPECT_EQ(r.samples, ref.samples) << what;
      EXPECT_EQ(r.bound_samples, ref.bound_samples) << what;
    }
  }
  // the default field's kernel compiled for more resident blocks (fewer registers, spills), and
  // launched on fewer blocks than fit (one an SM: every lane takes many edges)
  const EdgeResults ref = check_edges_host(Backend::kCpu, view_of(cpu), e.a, e.b, e.env, {});
  for (const auto& [blocks, fewer] : std::vector<std::pair<int32_t, bool>>{
           {4, false}, {5, false}, {6, false}, {8, false}, {1, true}, {3, true}}) {
    EdgeCheckParams p;
    (fewer ? p.lane_resident_blocks : p.lane_blocks_per_sm) = blocks;
    const EdgeResults r = check_edges_host(Backend::kCuda, view_of(gpu), e.a, e.b, e.env, p);
    const std::string what =
        (fewer ? "lane_resident_blocks " : "lane_blocks_per_sm ") + std::to_string(blocks);
    EXPECT_EQ(r.free, ref.free) << what;
    EXPECT_EQ(r.free_length_m, ref.free_length_m) << what;
    EXPECT_EQ(r.samples, ref.samples) << what;
  }
  // each block on its own share of the batch (lane_partition), a share a resident block and one
  // an SM (a share of many edges a lane); the plain kernel (no memo) takes the same path
  for (const int32_t blocks : {0, 1})
    for (const bool memo : {true, false}) {
      EdgeCheckParams p;
      p.lane_partition = true;
      p.lane_resident_blocks = blocks;
      p.cell_memo = memo;
      const EdgeResults r = check_edges_host(Backend::kCuda, view_of(gpu), e.a, e.b, e.env, p);
      const std::string what = "lane_partition, lane_resident_blocks " + std::to_string(blocks) +
                               (memo ? "" : ", no memo");
      EXPECT_EQ(r.free, ref.free) << what;
      EXPECT_EQ(r.free_length_m, ref.free_length_m) << what;
      EXPECT_EQ(r.samples, ref.samples) << what;
    }
  // the cell-slope stride, memo on and off, refilling lanes and a thread per edge
  for (const bool memo : {true, false})
    for (const int32_t steps : {0, 2}) {
      EdgeCheckParams p;
      p.cell_slope = true;
      p.cell_memo = memo;
      p.lane_steps = steps;
      const EdgeResults want = check_edges_host(Backend::kCpu, view_of(cpu), e.a, e.b, e.env, p);
      const EdgeResults r = check_edges_host(Backend::kCuda, view_of(gpu), e.a, e.b, e.env, p);
      const std::string what = std::string("cell slope, ") + (memo ? "memo" : "no memo") +
                               ", lane_steps " + std::to_string(steps);
      EXPECT_EQ(r.free, want.free) << what;
      EXPECT_EQ(r.free_length_m, want.free_length_m) << what;
      EXPECT_EQ(r.samples, want.samples) << what;
    }
  // the checker's own region order (lane_region_voxels), regions of one voxel to larger than the
  // grid
  for (const int32_t voxels : {1, 3, 6, 4096}) {
    EdgeCheckParams p;
    p.lane_region_voxels = voxels;
    const EdgeResults r = check_edges_host(Backend::kCuda, view_of(gpu), e.a, e.b, e.env, p);
    const std::string what = "lane_region_voxels " + std::to_string(voxels);
    EXPECT_EQ(r.free, ref.free) << what;
    EXPECT_EQ(r.free_length_m, ref.free_length_m) << what;
    EXPECT_EQ(r.samples, ref.samples) << what;
  }
  {  // the bounded march's bound strides put back too
    EdgeCheckParams p;
    p.bound = cpu_bounds.view();
    const EdgeResults want = check_edges_host(Backend::kCpu, view_of(cpu), e.a, e.b, e.env, p);
    p.bound = gpu_bounds.view();
    p.lane_region_voxels = 6;
    const EdgeResults r = check_edges_host(Backend::kCuda, view_of(gpu), e.a, e.b, e.env, p);
    EXPECT_EQ(r.free, want.free);
    EXPECT_EQ(r.free_length_m, want.free_length_m);
    EXPECT_EQ(r.samples, want.samples);
    EXPECT_EQ(r.bound_samples, want.bound_samples);
  }
  // every grid form the kernel fixes per launch (with_grid_form): the same floats at a resolution
  // that is not a power of two, and read as grids one voxel along x
  for (const testing::GridFormViews& f : testing::grid_form_views(view_of(cpu), view_of(gpu))) {
    const EdgeResults want = check_edges_host(Backend::kCpu, f.cpu, e.a, e.b, e.env, {});
    const EdgeResults r = check_edges_host(Backend::kCuda, f.gpu, e.a, e.b, e.env, {});
    testing::expect_same_results(r, want, f.name);
  }
}

// The exact march reading its corners from corner quads (EdgeCheckParams::quads) gives every
// verdict, free length and sample count of the float field's, bit for bit: with and without the
// memo, on every backend, and on CUDA a thread per edge and refilling lanes alike.
TEST(EdgeCheck, CornerQuadsChangeNoResult) {
  const EdgeSet e = forest_edges(kLaneMinEdges + 777, 9);
  const Worlds cpu = forest_batch(Backend::kCpu);
  const EdgeResults ref = check_edges_host(Backend::kCpu, view_of(cpu), e.a, e.b, e.env, {});
  for (Backend b : testing::backends_under_test()) {
    const Worlds w = forest_batch(b);
    const CornerQuads quads(b, view_of(w));
    for (const bool memo : {true, false})
      for (const int32_t steps : {0, 2}) {
        EdgeCheckParams p;
        p.quads = quads.view();
        p.cell_memo = memo;
        p.lane_steps = steps;
        const EdgeResults r = check_edges_host(b, view_of(w), e.a, e.b, e.env, p);
        const std::string what = std::string(backend_name(b)) + (memo ? ", memo" : ", plain") +
                                 ", lane_steps " + std::to_string(steps);
        EXPECT_EQ(r.free, ref.free) << what;
        EXPECT_EQ(r.free_length_m, ref.free_length_m) << what;
        EXPECT_EQ(r.samples, ref.samples) << what;
      }
  }
}

TEST(EdgeCheck, StepBudgetExhaustedIsBlockedAndBadParamsThrow) {
  const Backend b = Backend::kCpu;
  const MapWorld w = build_named_map(b, NamedMap::kWindow);
  EdgeCheckParams p;
  // along the wall, 1 m in front of it: free, but strides are short (about 0.65 m of slack)
  const Vec3 a = make_vec3(19, 1, 11), c = make_vec3(19, 12, 11);
  EXPECT_EQ(check_edges_host(b, w.view(), {a}, {c}, {0}, p).free[0], 1);
  p.max_steps = 3;  // cannot reach the far end in three strides
  const EdgeResults r = check_edges_host(b, w.view(), {a}, {c}, {0}, p);
  EXPECT_EQ(r.free[0], 0);
  EXPECT_EQ(r.samples[0], 3);
  p.max_steps = 0;
  EXPECT_THROW(check_edges_host(b, w.view(), {a}, {c}, {0}, p), std::exception);
  p = EdgeCheckParams();
  EXPECT_THROW(check_edges_host(b, w.view(), {a}, {c}, {3}, p), std::exception);
  for (const int32_t steps : {-1, 65}) {
    p.lane_steps = steps;
    EXPECT_THROW(check_edges_host(b, w.view(), {a}, {c}, {0}, p), InputError) << steps;
  }
  p = EdgeCheckParams();
  for (const int32_t blocks : {0, 3, 7, 9}) {
    p.lane_blocks_per_sm = blocks;
    EXPECT_THROW(check_edges_host(b, w.view(), {a}, {c}, {0}, p), InputError) << blocks;
  }
  p = EdgeCheckParams();
  for (const int32_t blocks : {-1, 33}) {
    p.lane_resident_blocks = blocks;
    EXPECT_THROW(check_edges_host(b, w.view(), {a}, {c}, {0}, p), InputError) << blocks;
  }
  p = EdgeCheckParams();
  for (const int32_t voxels : {-1, 4097}) {
    p.lane_region_voxels = voxels;
    EXPECT_THROW(check_edges_host(b, w.view(), {a}, {c}, {0}, p), InputError) << voxels;
  }
}

}  // namespace
}  // namespace aerobatch
