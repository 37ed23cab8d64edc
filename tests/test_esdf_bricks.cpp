// The field in bricks (kernels/trace/esdf_brick_field.h, envs/esdf_bricks.h): the layout puts every
// voxel of a grid at its own place, each 2 x 2 x 2 block of voxels in one 32-byte sector and each
// 4 x 4 x 2 block in one 128-byte line (checked voxel by voxel against those rules, not the
// layout's formulas); the brick field's value at any point, inside the grid or out, NaN included,
// is the float field's bit for bit, on grids of every shape and on either backend; the edge
// checker on bricks gives the float field's verdicts, free lengths and sample counts bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "envs/corner_quads.h"
#include "envs/esdf_bricks.h"
#include "host/error.h"
#include "kernels/trace/esdf_brick_field.h"
#include "kernels/trace/esdf_field.h"
#include "planners/edge_check.h"
#include "tests/support/backends.h"
#include "tests/support/forest_edges.h"

namespace aerobatch {
namespace {

using testing::EdgeSet;
using testing::forest_batch;
using testing::forest_edges;
using testing::view_of;
using testing::Worlds;

const std::vector<GridShape> kShapes = {{80, 80, 24}, {5, 3, 7}, {1, 6, 5}, {7, 1, 1},
                                        {1, 1, 1},    {4, 4, 2}, {9, 13, 3}};

TEST(EsdfBricks, EveryVoxelHasItsOwnPlaceInItsSectorAndLine) {
  for (const GridShape s : kShapes) {
    const BrickLayout l = brick_layout(s);
    const std::string what =
        std::to_string(s.nx) + " x " + std::to_string(s.ny) + " x " + std::to_string(s.nz);
    std::set<uint32_t> seen;
    for (int32_t z = 0; z < s.nz; ++z)
      for (int32_t y = 0; y < s.ny; ++y)
        for (int32_t x = 0; x < s.nx; ++x) {
          const uint32_t at = l.at(x, y, z);
          ASSERT_LT(int64_t(at), l.floats) << what;
          ASSERT_TRUE(seen.insert(at).second) << what << ": two voxels at " << at;
          // the voxel's 2 x 2 x 2 block shares its 8-float sector, its 4 x 4 x 2 block its line
          const uint32_t sector_first = l.at(x & ~1, y & ~1, z & ~1) / 8;
          const uint32_t line_first = l.at(x & ~3, y & ~3, z & ~1) / 32;
          ASSERT_EQ(at / 8, sector_first) << what << " at " << x << ", " << y << ", " << z;
          ASSERT_EQ(at / 32, line_first) << what << " at " << x << ", " << y << ", " << z;
        }
    // the padding is less than a line along x and y and a sector pair along z
    EXPECT_EQ(l.floats, int64_t((s.nx + 3) / 4 * 4) * ((s.ny + 3) / 4 * 4) * ((s.nz + 1) / 2 * 2))
        << what;
  }
}

// n_envs envs of random values on `shape`, at resolution `res`
struct RandomWorlds {
  std::vector<float> host;
  EsdfBatchView view;
  RandomWorlds(GridShape shape, int64_t n_envs, float res, uint32_t seed) {
    std::mt19937 g(seed);
    std::uniform_real_distribution<float> u(-2.0f, 3.0f);
    host.resize(size_t(shape.voxels() * n_envs));
    for (float& v : host) v = u(g);
    view.distance_m = host.data();
    view.n_envs = n_envs;
    view.shape = shape;
    view.resolution_m = res;
    view.origin_m = make_vec3(-1.0f, 2.0f, 0.5f);
  }
};

TEST(EsdfBricks, BrickFieldEqualsTheFloatFieldEverywhere) {
  const float nan = std::nanf("");
  for (const GridShape s : kShapes)
    for (const float res : {0.5f, 0.3f}) {
      const RandomWorlds w(s, 3, res, 7);
      for (const Backend b : testing::backends_under_test()) {
        Buffer<float> field = buffer_from_host(b, w.host);
        EsdfBatchView on = w.view;
        on.distance_m = field.data();
        const EsdfBricks bricks(b, on);
        // the bricks built on b, read on the host against the host's float field
        const std::vector<float> copy = bricks.floats().to_host();
        EsdfBrickBatchView bv = bricks.view();
        ASSERT_EQ(int64_t(copy.size()), bv.layout.floats * w.view.n_envs);
        bv.bricks = copy.data();
        std::mt19937 g(11);
        const Vec3 lo = w.view.origin_m - make_vec3(1.0f, 1.0f, 1.0f);
        const Vec3 span =
            make_vec3(float(s.nx), float(s.ny), float(s.nz)) * res + make_vec3(2.0f, 2.0f, 2.0f);
        std::uniform_real_distribution<float> u(0.0f, 1.0f);
        for (int64_t env = 0; env < w.view.n_envs; ++env) {
          const EsdfEnvField<> flat = esdf_env_field(w.view, env);
          const EsdfBrickField<> brick = esdf_brick_field(flat, bv, env);
          for (int k = 0; k < 4000; ++k) {
            Vec3 p = lo + make_vec3(u(g) * span.x, u(g) * span.y, u(g) * span.z);
            if (k % 500 == 1) p.x = nan;
            if (k % 500 == 2) p.z = nan;
            if (k % 500 == 3) p = w.view.origin_m;  // a corner voxel's centre
            const float want = flat(p), got = brick(p);
            ASSERT_EQ(std::memcmp(&want, &got, sizeof want), 0)
                << s.nx << " x " << s.ny << " x " << s.nz << ", " << backend_name(b) << ", env "
                << env << ", point " << k << ": " << got << " against " << want;
          }
        }
      }
    }
}

// The edge checker on bricks gives the float field's results bit for bit: the march through the
// memo and without it, with and without the cell slope, and the rounds of probes through the memo,
// on every backend, and on CUDA a thread per edge and refilling lanes alike
TEST(EsdfBricks, EdgeChecksOnBricksChangeNoResult) {
  const EdgeSet e = forest_edges(kLaneMinEdges + 4321, 13);
  const Worlds cpu = forest_batch(Backend::kCpu);
  for (const int32_t points : {0, 2, 3})  // the march, rounds of 2 and 3 probes
    for (const bool slope : {false, true}) {
      EdgeCheckParams p;
      p.cell_slope = slope;
      p.probe_points = points;
      const EdgeResults want = check_edges_host(Backend::kCpu, view_of(cpu), e.a, e.b, e.env, p);
      for (const Backend b : testing::backends_under_test()) {
        const Worlds w = forest_batch(b);
        const EsdfBricks bricks(b, view_of(w));
        for (const bool memo : {true, false})
          for (const int32_t steps : {0, 2}) {
            if (points && !memo) continue;  // the probes read bricks through the memo only
            EdgeCheckParams q = p;
            q.bricks = bricks.view();
            q.cell_memo = memo;
            q.lane_steps = steps;
            const EdgeResults r = check_edges_host(b, view_of(w), e.a, e.b, e.env, q);
            testing::expect_same_results(r, want,
                                         std::string(backend_name(b)) + ", probe_points " +
                                             std::to_string(points) + (slope ? ", slope" : "") +
                                             (memo ? ", memo" : ", plain") + ", lane_steps " +
                                             std::to_string(steps));
          }
      }
    }
}

TEST(EsdfBricks, EdgeChecksRefuseBricksWithOtherFields) {
  const Worlds w = forest_batch(Backend::kCpu);
  const EsdfBricks bricks(Backend::kCpu, view_of(w));
  const EdgeSet e = forest_edges(10, 3);
  const CornerQuads quads(Backend::kCpu, view_of(w));
  EdgeCheckParams p;
  p.bricks = bricks.view();
  p.quads = quads.view();
  try {
    check_edges_host(Backend::kCpu, view_of(w), e.a, e.b, e.env, p);
    ADD_FAILURE() << "bricks with quads were accepted";
  } catch (const InputError& err) {
    EXPECT_EQ(err.field(), "bricks");
  }
  p.quads = {};
  p.probe_points = 2;
  p.cell_memo = false;
  EXPECT_THROW(check_edges_host(Backend::kCpu, view_of(w), e.a, e.b, e.env, p), InputError);
  p.probe_points = 0;
  p.cell_memo = true;
  p.lane_blocks_per_sm = 5;
  EXPECT_THROW(check_edges_host(Backend::kCpu, view_of(w), e.a, e.b, e.env, p), InputError);
}

}  // namespace
}  // namespace aerobatch
