// World generation: world k is a pure function of (spec, k) (batch-independent, run-to-run
// identical, seed-dependent), its scenario is sound (start and goal inside the grid with the
// promised clearance in the interpolated field), its metadata is right (free voxels, volume,
// JSON), each family's geometry has the shape it claims, and bad specs are refused with an
// InputError that names the field.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "envs/families/family.h"
#include "envs/families/params.h"
#include "envs/field_query.h"
#include "envs/world_batch.h"
#include "envs/world_export.h"
#include "host/buffer.h"
#include "host/error.h"
#include "tests/support/backends.h"

namespace aerobatch {
namespace {

const Family kAllFamilies[] = {Family::kEmpty, Family::kForest, Family::kWindow, Family::kBoxes,
                               Family::kMaze};

WorldSpec spec_of(Family f, uint64_t seed = 0) {
  WorldSpec spec;
  spec.family = f;
  spec.seed = seed;
  return spec;
}

struct HostWorlds {
  std::vector<uint8_t> occupancy;
  std::vector<float> esdf;
  std::vector<WorldInfo> info;
  int64_t voxels = 0;
};

HostWorlds generate_host(Backend b, const WorldSpec& spec, uint64_t first, int64_t count) {
  const WorldBatch batch = WorldBatch::generate(b, spec, first, count);
  HostWorlds h;
  h.occupancy = batch.occupancy().to_host();
  h.esdf = batch.esdf().to_host();
  h.info = batch.info();
  h.voxels = spec.shape.voxels();
  EXPECT_EQ(int64_t(h.occupancy.size()), count * h.voxels);
  EXPECT_EQ(int64_t(h.esdf.size()), count * h.voxels);
  return h;
}

// The first index where two byte ranges differ, or -1.
int64_t first_mismatch(const void* a, const void* b, int64_t bytes) {
  const auto* x = static_cast<const unsigned char*>(a);
  const auto* y = static_cast<const unsigned char*>(b);
  for (int64_t i = 0; i < bytes; ++i)
    if (x[i] != y[i]) return i;
  return -1;
}

std::string label(Family f, Backend b) {
  return std::string(family_name(f)) + " on " + backend_name(b);
}

class WorldsPerFamily : public ::testing::TestWithParam<Family> {};

// ---- determinism --------------------------------------------------------------------------------

TEST_P(WorldsPerFamily, BatchMemberEqualsWorldAloneAndRunsRepeat) {
  const Family f = GetParam();
  const WorldSpec spec = spec_of(f, 42);
  for (Backend b : testing::backends_under_test()) {
    const HostWorlds batch = generate_host(b, spec, 0, 64);
    const int64_t v = batch.voxels;
    for (uint64_t k : {0u, 1u, 31u, 63u}) {
      const HostWorlds alone = generate_host(b, spec, k, 1);
      EXPECT_EQ(first_mismatch(batch.occupancy.data() + k * v, alone.occupancy.data(), v), -1)
          << label(f, b) << " world " << k << " occupancy";
      EXPECT_EQ(first_mismatch(batch.esdf.data() + k * v, alone.esdf.data(), v * 4), -1)
          << label(f, b) << " world " << k << " esdf (byte index)";
      EXPECT_EQ(alone.info[0].index, k);
      EXPECT_EQ(alone.info[0].free_voxels, batch.info[k].free_voxels);
    }
    const HostWorlds again = generate_host(b, spec, 0, 64);
    EXPECT_EQ(first_mismatch(batch.occupancy.data(), again.occupancy.data(), 64 * v), -1)
        << label(f, b) << " occupancy run to run";
    EXPECT_EQ(first_mismatch(batch.esdf.data(), again.esdf.data(), 64 * v * 4), -1)
        << label(f, b) << " esdf run to run (byte index)";
  }
}

TEST_P(WorldsPerFamily, SeedsAndIndicesGiveDifferentWorlds) {
  const Family f = GetParam();
  for (Backend b : testing::backends_under_test()) {
    const HostWorlds s0 = generate_host(b, spec_of(f, 0), 0, 4);
    const HostWorlds s1 = generate_host(b, spec_of(f, 1), 0, 4);
    const int64_t v = s0.voxels;
    for (int64_t k = 0; k < 4; ++k) {
      const int64_t diff =
          first_mismatch(s0.occupancy.data() + k * v, s1.occupancy.data() + k * v, v);
      if (f == Family::kEmpty)
        EXPECT_EQ(diff, -1) << label(f, b) << " world " << k;
      else
        EXPECT_NE(diff, -1) << label(f, b) << " world " << k << ": seeds 0 and 1 agree";
    }
    for (int64_t k = 1; k < 4; ++k) {
      const int64_t diff = first_mismatch(s0.occupancy.data(), s0.occupancy.data() + k * v, v);
      if (f == Family::kEmpty)
        EXPECT_EQ(diff, -1) << label(f, b) << " world " << k;
      else
        EXPECT_NE(diff, -1) << label(f, b) << " worlds 0 and " << k << " agree";
    }
  }
}

// ---- scenario and metadata ----------------------------------------------------------------------

TEST_P(WorldsPerFamily, StartAndGoalInsideWithClearance) {
  const Family f = GetParam();
  for (float clearance : {1.0f, 2.5f}) {
    WorldSpec spec = spec_of(f, 9);
    spec.clearance_m = clearance;
    const Vec3 lo = spec.low_m(), hi = spec.high_m();
    for (Backend b : testing::backends_under_test()) {
      const int64_t n = 8;
      const WorldBatch batch = WorldBatch::generate(b, spec, 100, n);
      std::vector<float> pts;
      for (const WorldInfo& w : batch.info()) {
        for (Vec3 p : {w.scenario.start_m, w.scenario.goal_m}) {
          EXPECT_TRUE(p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z &&
                      p.z <= hi.z)
              << label(f, b) << " world " << w.index << " point (" << p.x << ", " << p.y << ", "
              << p.z << ") outside the grid";
          pts.insert(pts.end(), {p.x, p.y, p.z});
        }
      }
      Buffer<float> d_pts = buffer_from_host(b, pts);
      Buffer<float> d_dist(b, 2 * n);
      d_dist.fill_bytes(0xFF);
      query_field(b, batch.view(), d_pts.data(), 2, d_dist.data(), nullptr);
      const std::vector<float> dist = d_dist.to_host();
      for (int64_t q = 0; q < 2 * n; ++q)
        EXPECT_GE(dist[size_t(q)], clearance)
            << label(f, b) << " world " << batch.info()[size_t(q / 2)].index
            << (q % 2 ? " goal" : " start") << " clearance " << clearance;
    }
  }
}

TEST_P(WorldsPerFamily, FreeVoxelsAndVolumeMatchAnIndependentCount) {
  const Family f = GetParam();
  WorldSpec spec = spec_of(f, 3);
  spec.resolution_m = 0.4f;
  spec.shape = GridShape{61, 47, 29};
  for (Backend b : testing::backends_under_test()) {
    const HostWorlds h = generate_host(b, spec, 5, 6);
    for (size_t e = 0; e < h.info.size(); ++e) {
      const auto begin = h.occupancy.begin() + int64_t(e) * h.voxels;
      const int64_t zeros = std::count(begin, begin + h.voxels, uint8_t(0));
      const int64_t ones = std::count(begin, begin + h.voxels, uint8_t(1));
      EXPECT_EQ(zeros + ones, h.voxels) << label(f, b) << ": occupancy bytes are 0 or 1";
      EXPECT_EQ(h.info[e].free_voxels, zeros) << label(f, b) << " env " << e;
      EXPECT_EQ(h.info[e].index, 5u + e);
      const double res = double(spec.resolution_m);
      EXPECT_DOUBLE_EQ(h.info[e].free_volume_m3, double(zeros) * res * res * res)
          << label(f, b) << " env " << e;
    }
  }
}

TEST_P(WorldsPerFamily, MetadataJsonHasEveryEnv) {
  const Family f = GetParam();
  WorldSpec spec = spec_of(f, 77);
  spec.origin_m = make_vec3(-10.0f, 2.5f, 0.25f);
  const WorldBatch batch = WorldBatch::generate(Backend::kCpu, spec, 10, 3);
  const nlohmann::json doc = nlohmann::json::parse(world_metadata_json(batch));
  ASSERT_TRUE(doc.contains("shape"));
  EXPECT_EQ(doc["shape"], nlohmann::json::array({3, spec.shape.nz, spec.shape.ny, spec.shape.nx}));
  ASSERT_TRUE(doc.contains("envs"));
  ASSERT_TRUE(doc["envs"].is_array());
  ASSERT_EQ(doc["envs"].size(), 3u);
  const auto vec_eq = [](const nlohmann::json& j, Vec3 v) {
    return j.is_array() && j.size() == 3 && j[0].get<float>() == v.x && j[1].get<float>() == v.y &&
           j[2].get<float>() == v.z;
  };
  for (size_t e = 0; e < 3; ++e) {
    const nlohmann::json& env = doc["envs"][e];
    for (const char* key : {"resolution", "origin", "dims", "family", "seed", "start", "goal"})
      ASSERT_TRUE(env.contains(key)) << family_name(f) << " env " << e << " lacks " << key;
    const WorldInfo& w = batch.info()[e];
    EXPECT_EQ(env["index"].get<uint64_t>(), 10u + e);
    EXPECT_EQ(env["family"].get<std::string>(), family_name(f));
    EXPECT_EQ(env["seed"].get<uint64_t>(), 77u);
    EXPECT_EQ(env["resolution"].get<float>(), spec.resolution_m);
    EXPECT_TRUE(vec_eq(env["origin"], spec.origin_m)) << env["origin"].dump();
    EXPECT_EQ(env["dims"], nlohmann::json::array({spec.shape.nx, spec.shape.ny, spec.shape.nz}));
    EXPECT_TRUE(vec_eq(env["start"], w.scenario.start_m)) << env["start"].dump();
    EXPECT_TRUE(vec_eq(env["goal"], w.scenario.goal_m)) << env["goal"].dump();
    EXPECT_EQ(env["free_voxels"].get<int64_t>(), w.free_voxels);
  }
}

// ---- geometry -----------------------------------------------------------------------------------

double obstacle_fraction(const HostWorlds& h) {
  const int64_t occupied = std::count(h.occupancy.begin(), h.occupancy.end(), uint8_t(1));
  return double(occupied) / double(h.occupancy.size());
}

// Default parameters on the default 80 x 80 x 24 grid at 0.5 m (40 x 40 x 12 m). The ranges are
// estimates from the family parameters with generous margins, not measurements:
//  empty: nothing, exactly 0.
//  forest: cylinders of mean area pi E[r^2] = 1.39 m^2 (r ~ U(0.4, 0.9)) per 3.5 x 3.5 m cell,
//    over the full 12 m height: ~11 % in the planted part; fewer cells near the high edges.
//    Range 3 - 20 %.
//  window: one 0.5 m wall = one voxel plane of 80 (1.25 %) less a 3.2 x 3.2 m window. 0.8 - 1.3 %.
//  boxes: 0.8 of 11 x 11 m periods hold a building of ~6.5 x 6.5 m footprint, ~7 of 12 m tall:
//    ~16 %. Range 5 - 35 %.
//  maze: closed walls of 0.5 m on a 4 m cell lattice (~half of them open) plus the solid strip
//    past the last whole cell (39.5 m of extent holds 9 cells: 3.5 m of 40 on each of x and y).
//    Range 10 - 45 %.
struct FractionRange {
  double lo, hi;
};
FractionRange expected_fraction(Family f) {
  switch (f) {
    case Family::kEmpty: return {0.0, 0.0};
    case Family::kForest: return {0.03, 0.20};
    case Family::kWindow: return {0.008, 0.013};
    case Family::kBoxes: return {0.05, 0.35};
    case Family::kMaze: return {0.10, 0.45};
  }
  return {0.0, 1.0};
}

TEST_P(WorldsPerFamily, ObstacleFractionInRange) {
  const Family f = GetParam();
  const HostWorlds h = generate_host(Backend::kCpu, spec_of(f, 0), 0, 8);
  const FractionRange r = expected_fraction(f);
  for (int64_t e = 0; e < 8; ++e) {
    const auto begin = h.occupancy.begin() + e * h.voxels;
    const double frac = double(std::count(begin, begin + h.voxels, uint8_t(1))) / double(h.voxels);
    EXPECT_GE(frac, r.lo) << family_name(f) << " world " << e;
    EXPECT_LE(frac, r.hi) << family_name(f) << " world " << e;
  }
}

INSTANTIATE_TEST_SUITE_P(Families, WorldsPerFamily, ::testing::ValuesIn(kAllFamilies),
                         [](const ::testing::TestParamInfo<Family>& param_info) {
                           return std::string(family_name(param_info.param));
                         });

TEST(Worlds, SparseForestHasFewerObstaclesThanDense) {
  WorldSpec dense = spec_of(Family::kForest, 4), sparse = dense;
  ASSERT_EQ(dense.forest.spacing_m, 3.5f);
  set_family_param(sparse, "spacing=6");
  ASSERT_EQ(sparse.forest.spacing_m, 6.0f);
  for (Backend b : testing::backends_under_test()) {
    const double fd = obstacle_fraction(generate_host(b, dense, 0, 8));
    const double fs = obstacle_fraction(generate_host(b, sparse, 0, 8));
    EXPECT_LT(fs, fd) << backend_name(b);
    EXPECT_GT(fs, 0.0) << backend_name(b);
  }
}

// Forests, boxes and mazes are generated from a table of their columns (evaluated once per
// column): every voxel must still be what the family's own per-voxel rule gives, on every backend,
// and (outside the keep-out balls) a column's occupied voxels must be what the geometry says of
// columns: a forest's all of its voxels below the trees' height and none above, a building's a
// run from the ground up, a maze's all or none. Trees lower than the grid and an odd spacing;
// odd grid sizes for boxes and mazes.
TEST(Worlds, ColumnTablesGiveThePerVoxelRule) {
  WorldSpec forest = spec_of(Family::kForest, 9);
  set_family_param(forest, "height=4.3");
  set_family_param(forest, "spacing=2.1");
  WorldSpec boxes = spec_of(Family::kBoxes, 4), maze = spec_of(Family::kMaze, 8);
  boxes.shape = GridShape{91, 67, 19};
  maze.shape = GridShape{77, 93, 9};
  for (const WorldSpec& spec : {forest, boxes, maze}) {
    const GridShape s = spec.shape;
    const uint64_t first = 17;
    const int64_t count = 4;
    for (Backend b : testing::backends_under_test()) {
      const std::string name = label(spec.family, b);
      const HostWorlds h = generate_host(b, spec, first, count);
      int64_t occupied = 0, above = 0;
      for (int64_t e = 0; e < count; ++e) {
        const Scenario sc = family_scenario(spec, first + uint64_t(e));
        for (int32_t j = 0; j < s.ny; ++j)
          for (int32_t i = 0; i < s.nx; ++i) {
            int below = -1;  // the column's voxel below this one, outside the keep-out balls
            for (int32_t k = 0; k < s.nz; ++k) {
              const uint8_t got = h.occupancy[size_t(e * h.voxels + s.index(i, j, k))];
              ASSERT_EQ(got, family_occupied(spec, first + uint64_t(e), sc, i, j, k) ? 1 : 0)
                  << name << " world " << e << " voxel " << i << "," << j << "," << k;
              occupied += got;
              const Vec3 p = spec.voxel_centre_m(i, j, k);
              const Vec3 ds = p - sc.start_m, dg = p - sc.goal_m;
              const float r = scenario_keep_out_m(spec);
              if (dot(ds, ds) < r * r || dot(dg, dg) < r * r) continue;
              if (spec.family == Family::kForest && p.z - spec.low_m().z > 4.3f) {
                ++above;
                ASSERT_EQ(got, 0) << name << ": above the trees";
              } else if (below >= 0 && spec.family == Family::kBoxes) {
                ASSERT_LE(int(got), below) << name << ": a building with a hole";
              } else if (below >= 0) {
                ASSERT_EQ(int(got), below) << name << ": not vertical";
              }
              if (!(spec.family == Family::kForest && p.z - spec.low_m().z > 4.3f)) below = got;
            }
          }
      }
      EXPECT_GT(occupied, 0) << name;
      if (spec.family == Family::kForest) {
        EXPECT_GT(above, 0) << name;
      }
    }
  }
}

// generate_occupancy against family_occupied voxel by voxel (no column table, no per-world draws
// made ahead, the keep-out test on every voxel), for every family, on every backend: grids whose
// rows end in a partial chunk of 16, whole aligned chunks, and whole chunks written through a
// pointer one byte off alignment. The output is poisoned first, so a voxel left unwritten fails.
TEST(Worlds, GenerationEqualsThePerVoxelRule) {
  const GridShape shapes[] = {{37, 21, 13}, {80, 24, 10}, {16, 9, 7}};
  for (Family f : kAllFamilies)
    for (const GridShape& shape : shapes)
      for (int offset : {0, 1}) {
        WorldSpec spec = spec_of(f, 5);
        spec.shape = shape;
        if (f == Family::kForest) set_family_param(spec, "height=2.1");  // planes above the trees
        const uint64_t first = 3;
        const int64_t count = 3;
        for (Backend b : testing::backends_under_test()) {
          const std::string name = label(f, b) + " " + std::to_string(shape.nx) + "x" +
                                   std::to_string(shape.ny) + "x" + std::to_string(shape.nz) +
                                   " offset " + std::to_string(offset);
          Buffer<uint8_t> occ(b, count * shape.voxels() + offset);
          occ.fill_bytes(0xAB);
          generate_occupancy(b, spec, first, count, occ.data() + offset);
          const std::vector<uint8_t> got = occ.to_host();
          for (int64_t e = 0; e < count; ++e) {
            const Scenario sc = family_scenario(spec, first + uint64_t(e));
            for (int32_t k = 0; k < shape.nz; ++k)
              for (int32_t j = 0; j < shape.ny; ++j)
                for (int32_t i = 0; i < shape.nx; ++i)
                  ASSERT_EQ(got[size_t(offset + e * shape.voxels() + shape.index(i, j, k))],
                            family_occupied(spec, first + uint64_t(e), sc, i, j, k) ? 1 : 0)
                      << name << " world " << e << " voxel " << i << "," << j << "," << k;
          }
        }
      }
}

// Boxes: streets are free, and inside each block the occupied voxels are one axis-aligned box
// standing on the ground (z index 0), except voxels in the keep-out balls about start and goal,
// which are free. Streets and blocks are found with integer arithmetic on voxel indices.
TEST(Worlds, BoxesAreStreetsAndGroundedBoxes) {
  const WorldSpec spec = spec_of(Family::kBoxes, 5);
  // the default grid (origin 0, 0.5 m voxels) in units of half a metre: street 6, period 22,
  // block 16; x = i half-metres
  ASSERT_EQ(spec.resolution_m, 0.5f);
  ASSERT_EQ(spec.boxes.street_m, 3.0f);
  ASSERT_EQ(spec.boxes.block_m, 8.0f);
  const int street = 6, period = 22, block = 16;
  const GridShape s = spec.shape;
  const double keep_out = double(spec.clearance_m) + 1.5 * double(spec.resolution_m);
  for (Backend b : testing::backends_under_test()) {
    const HostWorlds h = generate_host(b, spec, 0, 6);
    for (size_t e = 0; e < h.info.size(); ++e) {
      const uint8_t* occ = h.occupancy.data() + int64_t(e) * h.voxels;
      const Scenario sc = h.info[e].scenario;
      // 0: clear of both balls, 1: inside one, 2: too close to a ball's surface to call
      const auto keep_out_state = [&](int i, int j, int k) {
        int state = 0;
        for (Vec3 c : {sc.start_m, sc.goal_m}) {
          const double dx = 0.5 * i - c.x, dy = 0.5 * j - c.y, dz = 0.5 * k - c.z;
          const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
          if (std::fabs(d - keep_out) < 1e-4) return 2;
          if (d < keep_out) state = 1;
        }
        return state;
      };
      // block (a, c) -> bounding box of its occupied voxels
      const int blocks_x = s.nx / period + 1, blocks_y = s.ny / period + 1;
      struct Box {
        int i0 = 1 << 30, i1 = -1, j0 = 1 << 30, j1 = -1, k0 = 1 << 30, k1 = -1;
      };
      std::vector<Box> boxes(size_t(blocks_x * blocks_y));
      int buildings = 0;
      for (int k = 0; k < s.nz; ++k)
        for (int j = 0; j < s.ny; ++j)
          for (int i = 0; i < s.nx; ++i) {
            const bool o = occ[s.index(i, j, k)] != 0;
            const int ko = keep_out_state(i, j, k);
            if (ko == 1) {
              ASSERT_FALSE(o) << "boxes world " << e << " keep-out voxel occupied";
            }
            const int lx = i - street, ly = j - street;
            const bool in_street = lx < 0 || ly < 0 || lx % period >= block || ly % period >= block;
            if (in_street) {
              ASSERT_FALSE(o) << "boxes world " << e << " street voxel (" << i << "," << j << ","
                              << k << ") occupied";
              continue;
            }
            if (!o) continue;
            Box& bx = boxes[size_t((lx / period) * blocks_y + ly / period)];
            bx.i0 = std::min(bx.i0, i), bx.i1 = std::max(bx.i1, i);
            bx.j0 = std::min(bx.j0, j), bx.j1 = std::max(bx.j1, j);
            bx.k0 = std::min(bx.k0, k), bx.k1 = std::max(bx.k1, k);
          }
      for (const Box& bx : boxes) {
        if (bx.i1 < 0) continue;
        ++buildings;
        EXPECT_EQ(bx.k0, 0) << "boxes world " << e << ": a building does not stand on the ground";
        for (int k = bx.k0; k <= bx.k1; ++k)
          for (int j = bx.j0; j <= bx.j1; ++j)
            for (int i = bx.i0; i <= bx.i1; ++i)
              if (keep_out_state(i, j, k) == 0) {
                ASSERT_TRUE(occ[s.index(i, j, k)] != 0)
                    << "boxes world " << e << ": hole at (" << i << "," << j << "," << k
                    << ") in the building spanning i " << bx.i0 << ".." << bx.i1 << ", j " << bx.j0
                    << ".." << bx.j1 << ", k " << bx.k0 << ".." << bx.k1;
              }
      }
      EXPECT_GT(buildings, 2) << "boxes world " << e;
    }
  }
}

// Breadth-first search over free voxels (6-connected) of one (nz, ny, nx) occupancy grid: the
// number of steps from `from` to `to`, or -1 when `to` cannot be reached.
int64_t bfs_steps(const uint8_t* occ, GridShape s, int64_t from, int64_t to) {
  std::vector<int32_t> steps(size_t(s.voxels()), -1);
  std::deque<int64_t> queue{from};
  steps[size_t(from)] = 0;
  while (!queue.empty() && steps[size_t(to)] < 0) {
    const int64_t v = queue.front();
    queue.pop_front();
    const int i = int(v % s.nx), j = int((v / s.nx) % s.ny), k = int(v / (int64_t(s.nx) * s.ny));
    const int nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k},
                          {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
    for (const auto& n : nb) {
      if (n[0] < 0 || n[1] < 0 || n[2] < 0 || n[0] >= s.nx || n[1] >= s.ny || n[2] >= s.nz)
        continue;
      const int64_t w = s.index(n[0], n[1], n[2]);
      if (occ[w] || steps[size_t(w)] >= 0) continue;
      steps[size_t(w)] = steps[size_t(v)] + 1;
      queue.push_back(w);
    }
  }
  return steps[size_t(to)];
}

// Maze: start and goal are joined through free voxels, the maze is walled in on its low x and y
// sides (the search is not escaping around it), and a full-height wall across the middle
// disconnects them (the search can fail).
TEST(Worlds, MazeStartAndGoalAreConnected) {
  const WorldSpec spec = spec_of(Family::kMaze, 8);
  const GridShape s = spec.shape;
  const double res = double(spec.resolution_m);
  ASSERT_EQ(spec.origin_m.x, 0.0f);
  for (Backend b : testing::backends_under_test()) {
    const HostWorlds h = generate_host(b, spec, 0, 6);
    for (size_t e = 0; e < h.info.size(); ++e) {
      std::vector<uint8_t> occ(h.occupancy.begin() + int64_t(e) * h.voxels,
                               h.occupancy.begin() + int64_t(e + 1) * h.voxels);
      const auto voxel_at = [&](Vec3 p) {
        return s.index(int(std::lround(p.x / res)), int(std::lround(p.y / res)),
                       int(std::lround(p.z / res)));
      };
      const int64_t start = voxel_at(h.info[e].scenario.start_m);
      const int64_t goal = voxel_at(h.info[e].scenario.goal_m);
      ASSERT_EQ(occ[size_t(start)], 0) << "maze world " << e;
      ASSERT_EQ(occ[size_t(goal)], 0) << "maze world " << e;
      // the outer walls at x = 0 and y = 0 (wall 0.5 m: the voxel centres at 0)
      for (int k = 0; k < s.nz; ++k)
        for (int t = 0; t < s.nx; ++t) {
          ASSERT_TRUE(occ[size_t(s.index(0, t, k))]) << "maze world " << e << " west wall";
          ASSERT_TRUE(occ[size_t(s.index(t, 0, k))]) << "maze world " << e << " south wall";
        }
      const int64_t steps = bfs_steps(occ.data(), s, start, goal);
      EXPECT_GE(steps, 0) << "maze world " << e << ": goal not reachable from start";
      for (int k = 0; k < s.nz; ++k)
        for (int j = 0; j < s.ny; ++j) occ[size_t(s.index(s.nx / 2, j, k))] = 1;
      EXPECT_EQ(bfs_steps(occ.data(), s, start, goal), -1) << "maze world " << e << " walled";
    }
  }
}

// ---- validation ---------------------------------------------------------------------------------

// Runs `fn`, expecting an InputError whose field is `field` and whose message names it.
template <class Fn>
void expect_input_error(const std::string& field, Fn fn, const std::string& what) {
  try {
    fn();
    ADD_FAILURE() << what << ": no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), field) << what << ": " << e.what();
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << what << ": " << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": not an InputError: " << e.what();
  }
}

TEST(WorldsValidation, BadSpecsNameTheField) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (GridShape bad : {GridShape{1, 80, 24}, GridShape{80, 0, 24}, GridShape{80, 80, -3},
                        GridShape{5000, 80, 24}, GridShape{80, 80, 4097}}) {
    WorldSpec spec = spec_of(Family::kForest);
    spec.shape = bad;
    expect_input_error(
        "--dims", [&] { validate_world_spec(spec); },
        "dims " + std::to_string(bad.nx) + "," + std::to_string(bad.ny) + "," +
            std::to_string(bad.nz));
  }
  for (float res : {0.0f, -1.0f, nan, inf, -inf}) {
    WorldSpec spec = spec_of(Family::kMaze);
    spec.resolution_m = res;
    expect_input_error(
        "--resolution", [&] { validate_world_spec(spec); }, "resolution " + std::to_string(res));
  }
  for (float clearance : {nan, -0.5f, inf}) {
    WorldSpec spec = spec_of(Family::kEmpty);
    spec.clearance_m = clearance;
    expect_input_error(
        "clearance", [&] { validate_world_spec(spec); }, "clearance " + std::to_string(clearance));
  }
  {
    // 4 voxels of 0.5 m span 1.5 m: too narrow for 2 x the 1 m clearance
    WorldSpec spec = spec_of(Family::kEmpty);
    spec.shape = GridShape{80, 80, 4};
    expect_input_error(
        "--dims", [&] { validate_world_spec(spec); }, "grid too thin");
  }
  // generate validates too, and refuses an empty batch
  expect_input_error(
      "--count", [] { WorldBatch::generate(Backend::kCpu, spec_of(Family::kEmpty), 0, 0); },
      "count 0");
  {
    WorldSpec spec = spec_of(Family::kForest);
    spec.resolution_m = nan;
    expect_input_error(
        "--resolution", [&] { WorldBatch::generate(Backend::kCpu, spec, 0, 1); },
        "generate with NaN resolution");
  }
  // the last world's index must fit in 64 bits
  expect_input_error(
      "--first",
      [] { WorldBatch::generate(Backend::kCpu, spec_of(Family::kEmpty), UINT64_MAX, 2); },
      "first 2^64 - 1, count 2");
  EXPECT_NO_THROW(WorldBatch::generate(Backend::kCpu, spec_of(Family::kEmpty), UINT64_MAX, 1));
  // a good spec passes
  EXPECT_NO_THROW(validate_world_spec(spec_of(Family::kBoxes)));
}

TEST(WorldsValidation, BadParamsNameTheField) {
  WorldSpec spec = spec_of(Family::kForest);
  expect_input_error(
      "--param", [&] { set_family_param(spec, "nope", "1"); }, "unknown name");
  expect_input_error(
      "--param", [&] { set_family_param(spec, "nope=1"); }, "unknown assignment");
  // a parameter of another family is unknown to this one
  expect_input_error(
      "--param", [&] { set_family_param(spec, "cell=4"); }, "maze param on forest");
  for (const char* value : {"-3", "0.1", "1e9", "abc", "", "nan", "inf", "3.5x"})
    expect_input_error(
        "--param spacing", [&] { set_family_param(spec, "spacing", value); },
        std::string("spacing value '") + value + "'");
  for (const char* text : {"spacing", "=3", ""})
    expect_input_error(
        "--param", [&] { set_family_param(spec, std::string(text)); },
        std::string("assignment '") + text + "'");
  expect_input_error(
      "--param spacing", [&] { set_family_param(spec, "spacing="); }, "empty value");
  // none of the refusals changed the spec
  EXPECT_EQ(spec.forest.spacing_m, WorldSpec().forest.spacing_m);
  // good values are set, at the range's ends too
  set_family_param(spec, "spacing=0.5");
  EXPECT_EQ(spec.forest.spacing_m, 0.5f);
  set_family_param(spec, "clearance", "2");
  EXPECT_EQ(spec.clearance_m, 2.0f);
  WorldSpec boxes = spec_of(Family::kBoxes);
  set_family_param(boxes, "fill=1");
  EXPECT_EQ(boxes.boxes.fill, 1.0f);
  expect_input_error(
      "--param fill", [&] { set_family_param(boxes, "fill=1.01"); }, "fill > 1");
}

}  // namespace
}  // namespace aerobatch
