#include "envs/maps/named_maps.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>

#include "envs/esdf.h"
#include "envs/world_export.h"
#include "host/atomic_file.h"
#include "host/error.h"
#include "host/npy.h"

namespace aerobatch {

const char* named_map_name(NamedMap m) {
  switch (m) {
    case NamedMap::kEmpty: return "empty";
    case NamedMap::kForestSparse: return "forest_sparse";
    case NamedMap::kForestDense: return "forest_dense";
    case NamedMap::kWindow: return "window";
  }
  return "?";
}

std::vector<NamedMap> all_named_maps() {
  return {NamedMap::kEmpty, NamedMap::kForestSparse, NamedMap::kForestDense, NamedMap::kWindow};
}

NamedMap parse_named_map(const std::string& name, const std::string& field) {
  for (NamedMap m : all_named_maps())
    if (name == named_map_name(m)) return m;
  throw InputError(field, quoted(name), "empty, forest_sparse, forest_dense or window");
}

NamedMapSpec named_map_spec(NamedMap m) {
  NamedMapSpec s;
  s.map = m;
  s.shape = GridShape{80, 80, 24};
  s.resolution_m = 0.5f;
  s.origin_m = make_vec3(0.0f, 0.0f, 0.0f);
  switch (m) {
    case NamedMap::kEmpty:
      s.scenario.start_m = make_vec3(2, 2, 4);
      s.scenario.goal_m = make_vec3(36, 36, 8);
      break;
    case NamedMap::kForestSparse:
    case NamedMap::kForestDense:
      s.scenario.start_m = make_vec3(2, 2, 5);
      s.scenario.goal_m = make_vec3(36, 36, 5);
      s.map_seed = m == NamedMap::kForestSparse ? 11 : 12;
      s.spacing_m = m == NamedMap::kForestSparse ? 6.0f : 3.5f;
      break;
    case NamedMap::kWindow:
      s.shape = GridShape{80, 60, 24};
      s.scenario.start_m = make_vec3(4, 15, 6);
      s.scenario.goal_m = make_vec3(34, 15, 6);
      break;
  }
  return s;
}

namespace {
// the cylinders in double, in generation order (the occupancy test runs in double)
struct CylD {
  double x, y, r;
};
std::vector<CylD> cylinders_double(NamedMap m) {
  const NamedMapSpec s = named_map_spec(m);
  std::vector<CylD> out;
  if (s.map_seed == 0) return out;
  std::mt19937_64 rng(s.map_seed);
  auto u = [&rng] { return double(rng() >> 11) * (1.0 / 9007199254740992.0); };
  for (int a = 0; 4.0 + a * double(s.spacing_m) <= 38.0; ++a) {
    const double x = 4.0 + a * double(s.spacing_m);
    for (int b = 0; 2.0 + b * double(s.spacing_m) <= 38.0; ++b) {
      const double y = 2.0 + b * double(s.spacing_m);
      const double cx = x + (-0.8 + 1.6 * u());
      const double cy = y + (-0.8 + 1.6 * u());
      const double r = 0.4 + 0.5 * u();
      out.push_back(CylD{cx, cy, r});
    }
  }
  return out;
}
}  // namespace

std::vector<Cylinder> named_map_cylinders(NamedMap m) {
  std::vector<Cylinder> out;
  for (const CylD& c : cylinders_double(m))
    out.push_back(Cylinder{float(c.x), float(c.y), float(c.r)});
  return out;
}

std::vector<uint8_t> named_map_occupancy(NamedMap m) {
  const NamedMapSpec s = named_map_spec(m);
  const GridShape g = s.shape;
  std::vector<uint8_t> occ(size_t(g.voxels()), 0);
  const double res = s.resolution_m;
  if (m == NamedMap::kForestSparse || m == NamedMap::kForestDense) {
    const std::vector<CylD> cyl = cylinders_double(m);
    for (int32_t j = 0; j < g.ny; ++j)
      for (int32_t i = 0; i < g.nx; ++i) {
        const double px = i * res, py = j * res;
        bool inside = false;
        for (const CylD& c : cyl) {
          const double dx = px - c.x, dy = py - c.y;
          if (dx * dx + dy * dy < c.r * c.r) {
            inside = true;
            break;
          }
        }
        if (!inside) continue;
        for (int32_t k = 0; k < g.nz; ++k) {
          const double pz = k * res;
          if (pz >= 0.0 && pz <= 12.0) occ[size_t(g.index(i, j, k))] = 1;
        }
      }
  } else if (m == NamedMap::kWindow) {
    const int32_t i = 40;
    for (int32_t k = 0; k < g.nz; ++k)
      for (int32_t j = 0; j < g.ny; ++j) {
        const double py = j * res, pz = k * res;
        const bool window =
            (py - 15.0 < 1.6 && 15.0 - py < 1.6) && (pz - 6.0 < 1.6 && 6.0 - pz < 1.6);
        if (!window) occ[size_t(g.index(i, j, k))] = 1;
      }
  }
  return occ;
}

EsdfBatchView MapWorld::view() const {
  EsdfBatchView v;
  v.distance_m = esdf.data();
  v.n_envs = 1;
  v.shape = spec.shape;
  v.resolution_m = spec.resolution_m;
  v.origin_m = spec.origin_m;
  return v;
}

Vec3 MapWorld::low_m() const { return spec.origin_m; }
Vec3 MapWorld::high_m() const {
  return spec.origin_m +
         make_vec3(float(spec.shape.nx - 1), float(spec.shape.ny - 1), float(spec.shape.nz - 1)) *
             spec.resolution_m;
}

MapWorld build_named_map(Backend backend, NamedMap m) {
  MapWorld w;
  w.spec = named_map_spec(m);
  w.backend = backend;
  const std::vector<uint8_t> occ = named_map_occupancy(m);
  int64_t free = 0;
  for (uint8_t o : occ) free += o ? 0 : 1;
  w.free_voxels = free;
  const double r = w.spec.resolution_m;
  w.free_volume_m3 = double(free) * r * r * r;
  w.occupancy = buffer_from_host(backend, occ);
  w.esdf = Buffer<float>(backend, int64_t(occ.size()));
  signed_edt(backend, w.occupancy.data(), w.esdf.data(), 1, w.spec.shape, w.spec.resolution_m);
  return w;
}

void export_named_map(const MapWorld& w, const std::string& npy_path) {
  const GridShape s = w.spec.shape;
  auto vec = [](Vec3 v) { return nlohmann::json::array({v.x, v.y, v.z}); };
  nlohmann::json doc;
  doc["format"] = "aerobatch.worlds/1";
  doc["shape"] = {1, s.nz, s.ny, s.nx};
  doc["dtype"] = "float32";
  doc["layout"] = "[env][z][y][x], C order; voxel (i,j,k) centred at origin + resolution*(i,j,k)";
  doc["units"] = "m";
  doc["sign"] = "positive in free space, negative inside obstacles, distance to voxel faces";
  doc["cap_m"] = esdf_cap_m(s, w.spec.resolution_m);
  doc["outside"] =
      "nothing outside the grid is an obstacle; queries clamp to the voxel centres' box";
  nlohmann::json e;
  e["index"] = 0;
  e["map"] = named_map_name(w.spec.map);
  e["resolution"] = w.spec.resolution_m;
  e["origin"] = vec(w.spec.origin_m);
  e["dims"] = {s.nx, s.ny, s.nz};
  e["start"] = vec(w.spec.scenario.start_m);
  e["goal"] = vec(w.spec.scenario.goal_m);
  e["free_voxels"] = w.free_voxels;
  e["free_volume_m3"] = w.free_volume_m3;
  nlohmann::json params = nlohmann::json::object();
  if (w.spec.map_seed != 0) {
    params["map_seed"] = w.spec.map_seed;
    params["spacing"] = w.spec.spacing_m;
  }
  e["params"] = params;
  doc["envs"] = nlohmann::json::array({e});
  const std::vector<float> esdf = w.esdf.to_host();
  AtomicFileSet files;
  write_npy(files.temp_path_for(npy_path), NpyDtype::kFloat32, {1, s.nz, s.ny, s.nx}, esdf.data());
  {
    const std::string json_path = metadata_path_for(npy_path);
    std::ofstream f(files.temp_path_for(json_path));
    f << doc.dump(1) << "\n";
    if (!f) throw std::runtime_error("cannot write " + json_path);
  }
  files.commit();
}

}  // namespace aerobatch
