// The prototype's four fixture maps, reproduced exactly (FACTS.md "The prototype's planner
// table"): empty, forest_sparse, forest_dense and window, as one-world ESDF batches compatible
// with WorldBatch's layout (EsdfBatchView, (n, nz, ny, nx) float32 signed metres).
//
//   grid      80 x 80 x 24 voxels of 0.5 m (window: 80 x 60 x 24), voxel (0, 0, 0) centred at the
//             origin, so the box of voxel centres is [0, 39.5] x [0, 39.5 (29.5)] x [0, 11.5] m;
//   forests   vertical cylinders on a jittered grid: x = 4 + a * spacing, y = 2 + b * spacing up
//             to 38 m inclusive (x outer loop, y inner), spacing 6.0 (sparse, map seed 11) or 3.5
//             (dense, map seed 12); std::mt19937_64 seeded with the map seed, u = (bits >> 11) *
//             2^-53; per cylinder in this order: cx = x - 0.8 + 1.6 u, cy = y - 0.8 + 1.6 u,
//             radius = 0.4 + 0.5 u; height 0..12 m (the full grid height); a voxel is occupied
//             when its centre lies strictly inside a cylinder (computed in double);
//   window    a one-voxel wall on the plane i = 40 (x = 20 m) except the window |y - 15| < 1.6,
//             |z - 6| < 1.6 (voxel centres);
//   start/goal  empty (2,2,4) -> (36,36,8); forests (2,2,5) -> (36,36,5); window (4,15,6) ->
//             (34,15,6).
// Occupancy is made on the host (four small grids), the signed EDT on the requested backend.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "envs/families/family.h"
#include "host/backend.h"
#include "host/buffer.h"
#include "kernels/esdf/grid.h"

namespace aerobatch {

enum class NamedMap : int32_t { kEmpty = 0, kForestSparse, kForestDense, kWindow };

const char* named_map_name(NamedMap m);
// Throws InputError(field, quoted(name), "empty, forest_sparse, forest_dense or window").
NamedMap parse_named_map(const std::string& name, const std::string& field = "--map");
std::vector<NamedMap> all_named_maps();

struct NamedMapSpec {
  NamedMap map = NamedMap::kEmpty;
  GridShape shape;
  float resolution_m = 0.5f;
  Vec3 origin_m;
  Scenario scenario;
  uint64_t map_seed = 0;  // forests: 11 / 12; 0 otherwise
  float spacing_m = 0.0f;
};

NamedMapSpec named_map_spec(NamedMap m);

// The forest's cylinders (empty for other maps), in generation order: x_m, y_m, radius_m.
std::vector<Cylinder> named_map_cylinders(NamedMap m);

// (nz, ny, nx) occupancy on the host, 1 = occupied.
std::vector<uint8_t> named_map_occupancy(NamedMap m);

// One map's world on a backend: occupancy and signed ESDF (one env), metadata on the host.
struct MapWorld {
  NamedMapSpec spec;
  Backend backend = Backend::kCpu;
  Buffer<uint8_t> occupancy;  // (1, nz, ny, nx)
  Buffer<float> esdf;         // (1, nz, ny, nx), metres
  int64_t free_voxels = 0;
  double free_volume_m3 = 0.0;  // free voxels * resolution^3

  EsdfBatchView view() const;
  Vec3 low_m() const;  // box of voxel centres
  Vec3 high_m() const;
};

MapWorld build_named_map(Backend backend, NamedMap m);

// Writes the map's signed ESDF as float32 .npy of shape (1, NZ, NY, NX) and FILE.json beside it
// (metadata_path_for), in the layout of the family export (envs/world_export.h): the tensor's
// conventions, then one env with index 0, map, resolution, origin, dims, start, goal,
// free_voxels, free_volume_m3 and params (map_seed, spacing for the forests). Both files are
// written under temporary names and renamed together.
void export_named_map(const MapWorld& w, const std::string& npy_path);

}  // namespace aerobatch
