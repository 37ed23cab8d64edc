// Edge sets and worlds for the edge-check tests: the prototype's two forests as one batch, random
// and grazing edges over them, and the soundness check of a batch's results against dense
// sampling (tests/support/dense_edge_check.h).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "envs/maps/named_maps.h"
#include "host/buffer.h"
#include "planners/edge_check.h"
#include "tests/support/dense_edge_check.h"

namespace aerobatch::testing {

struct EdgeSet {
  std::vector<Vec3> a, b;
  std::vector<int32_t> env;
};

// Float rounding of the library's float interpolant against the double reference.
constexpr double kRoundingM = 2e-5;

inline std::array<double, 3> d3(Vec3 p) { return {double(p.x), double(p.y), double(p.z)}; }

struct Worlds {
  std::vector<MapWorld> maps;
  Buffer<float> esdf;  // the maps' fields as one batch (same grid shape required)
  std::vector<std::vector<float>> host;
};

// forest_sparse and forest_dense as envs 0 and 1 of one batch
Worlds forest_batch(Backend b);
EsdfBatchView view_of(const Worlds& w);
// the worlds' fields as dense-check grids, env by env
std::vector<DenseGrid> dense_grids(const Worlds& w);

// n_random random edges (0.05 to 4 m, alternating envs), then 200 grazing edges a cylinder of
// each forest (horizontal, passing at radius + 0.35 m + delta, |delta| <= 0.3 m)
EdgeSet forest_edges(int64_t n_random, uint32_t seed);

// n edges through the window map's wall (x = 20) near the window's rim: y in 11..19, z in 2..10,
// half-lengths 0.1 to 2 m on each side; env 0 of the window map
EdgeSet window_wall_edges(int n, uint32_t seed);
// The window map and its field on the host
struct WindowMap {
  MapWorld map;
  std::vector<float> host;
  // the field as a dense-check grid, reading `host` (valid while this object is)
  std::vector<DenseGrid> grids() const;
};
WindowMap window_map(Backend b);

// Views of the same worlds at every grid form a kernel fixes per launch (with_grid_form): the
// resolution as given and 0.3 m (not a power of two), each also read as grids one voxel along x
struct GridFormViews {
  std::string name;
  EsdfBatchView cpu, gpu;
};
std::vector<GridFormViews> grid_form_views(const EsdfBatchView& cpu, const EsdfBatchView& gpu);

// r's verdicts, free lengths and sample counts are want's (a gtest failure naming `what` if not)
void expect_same_results(const EdgeResults& r, const EdgeResults& want, const std::string& what);

// Every free edge is free under dense sampling (a gtest failure for the first that is not);
// returns the number of free edges.
int64_t expect_sound(const EdgeSet& e, const EdgeResults& r, const std::vector<DenseGrid>& grids,
                     double clearance);

// A sound form's results r beside the reference form's `ref` on the same edges (forest_edges:
// the first n_random random, the rest grazing)
struct VerdictComparison {
  int64_t grazing_free = 0;  // free grazing edges in r
  int64_t differ = 0;        // verdicts that differ from ref's
  int64_t samples = 0, ref_samples = 0;
};
VerdictComparison compare_verdicts(const EdgeResults& r, const EdgeResults& ref, size_t n_random);

}  // namespace aerobatch::testing
