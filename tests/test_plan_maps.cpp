// The prototype's four named maps: grid, scenario, and the occupancy re-derived here from the
// FACTS.md recipe (own generator loop), voxel for voxel; the ESDF is the library's signed EDT.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "envs/maps/named_maps.h"
#include "tests/support/dense_edge_check.h"

namespace aerobatch {
namespace {

struct RefCyl {
  double x, y, r;
};

std::vector<RefCyl> reference_cylinders(uint64_t seed, double spacing) {
  std::mt19937_64 g(seed);
  auto u = [&g] { return double(g() >> 11) / 9007199254740992.0; };
  std::vector<RefCyl> out;
  for (double x = 4.0; x <= 38.0; x += spacing)
    for (double y = 2.0; y <= 38.0; y += spacing) {
      RefCyl c;
      c.x = x - 0.8 + 1.6 * u();
      c.y = y - 0.8 + 1.6 * u();
      c.r = 0.4 + 0.5 * u();
      out.push_back(c);
    }
  return out;
}

TEST(NamedMaps, SpecsAreThePrototypes) {
  EXPECT_EQ(parse_named_map("forest_dense"), NamedMap::kForestDense);
  EXPECT_THROW(parse_named_map("forest"), std::exception);
  const NamedMapSpec e = named_map_spec(NamedMap::kEmpty);
  EXPECT_EQ(e.shape.nx, 80);
  EXPECT_EQ(e.shape.ny, 80);
  EXPECT_EQ(e.shape.nz, 24);
  EXPECT_EQ(e.resolution_m, 0.5f);
  EXPECT_EQ(e.scenario.goal_m.z, 8.0f);
  const NamedMapSpec w = named_map_spec(NamedMap::kWindow);
  EXPECT_EQ(w.shape.ny, 60);
  EXPECT_EQ(w.scenario.start_m.x, 4.0f);
  EXPECT_EQ(w.scenario.goal_m.x, 34.0f);
  EXPECT_EQ(named_map_cylinders(NamedMap::kForestSparse).size(), 6u * 7u);
  EXPECT_EQ(named_map_cylinders(NamedMap::kForestDense).size(), 10u * 11u);
}

TEST(NamedMaps, ForestOccupancyFollowsTheRecipe) {
  for (NamedMap m : {NamedMap::kForestSparse, NamedMap::kForestDense}) {
    const NamedMapSpec s = named_map_spec(m);
    const std::vector<RefCyl> cyl = reference_cylinders(s.map_seed, s.spacing_m);
    const std::vector<Cylinder> lib = named_map_cylinders(m);
    ASSERT_EQ(cyl.size(), lib.size());
    for (size_t i = 0; i < cyl.size(); ++i) {
      EXPECT_EQ(lib[i].x_m, float(cyl[i].x));
      EXPECT_EQ(lib[i].radius_m, float(cyl[i].r));
    }
    const std::vector<uint8_t> occ = named_map_occupancy(m);
    int64_t occupied = 0;
    for (int k = 0; k < s.shape.nz; ++k)
      for (int j = 0; j < s.shape.ny; ++j)
        for (int i = 0; i < s.shape.nx; ++i) {
          bool in = false;
          for (const RefCyl& c : cyl) {
            const double dx = i * 0.5 - c.x, dy = j * 0.5 - c.y;
            in = in || dx * dx + dy * dy < c.r * c.r;
          }
          ASSERT_EQ(occ[size_t(s.shape.index(i, j, k))], in ? 1 : 0) << i << " " << j << " " << k;
          occupied += in;
        }
    EXPECT_GT(occupied, 0);
  }
}

TEST(NamedMaps, WindowWall) {
  const NamedMapSpec s = named_map_spec(NamedMap::kWindow);
  const std::vector<uint8_t> occ = named_map_occupancy(NamedMap::kWindow);
  int64_t holes = 0, wall = 0;
  for (int k = 0; k < s.shape.nz; ++k)
    for (int j = 0; j < s.shape.ny; ++j)
      for (int i = 0; i < s.shape.nx; ++i) {
        const uint8_t o = occ[size_t(s.shape.index(i, j, k))];
        if (i != 40) {
          ASSERT_EQ(o, 0);
          continue;
        }
        const bool window = std::fabs(j * 0.5 - 15.0) < 1.6 && std::fabs(k * 0.5 - 6.0) < 1.6;
        ASSERT_EQ(o, window ? 0 : 1);
        holes += window;
        wall += o;
      }
  EXPECT_EQ(holes, 7 * 7);  // y 13.5..16.5, z 4.5..7.5
  EXPECT_EQ(wall, 60 * 24 - 49);
}

TEST(NamedMaps, EsdfAndScenarioClearance) {
  for (NamedMap m : all_named_maps()) {
    const MapWorld w = build_named_map(Backend::kCpu, m);
    const std::vector<float> d = w.esdf.to_host();
    testing::DenseGrid g{d.data(), w.spec.shape.nx, w.spec.shape.ny, w.spec.shape.nz,
                         0.5,      {0, 0, 0}};
    const Vec3 s = w.spec.scenario.start_m, e = w.spec.scenario.goal_m;
    EXPECT_GT(testing::dense_distance(g, {s.x, s.y, s.z}), 0.35) << named_map_name(m);
    EXPECT_GT(testing::dense_distance(g, {e.x, e.y, e.z}), 0.35) << named_map_name(m);
    EXPECT_GT(w.free_voxels, 0);
    EXPECT_DOUBLE_EQ(w.free_volume_m3, double(w.free_voxels) * 0.125);
    if (m == NamedMap::kEmpty) {
      EXPECT_EQ(w.free_voxels, w.spec.shape.voxels());
    }
  }
}

}  // namespace
}  // namespace aerobatch
