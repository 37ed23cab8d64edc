#include "envs/world_export.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "host/atomic_file.h"
#include "host/npy.h"
#include "kernels/esdf/grid.h"

namespace aerobatch {

namespace {
nlohmann::json vec_json(Vec3 v) { return nlohmann::json::array({v.x, v.y, v.z}); }
}  // namespace

std::string metadata_path_for(const std::string& npy_path) {
  const size_t slash = npy_path.find_last_of('/');
  const size_t dot = npy_path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash))
    return npy_path + ".json";
  return npy_path.substr(0, dot) + ".json";
}

std::string world_metadata_json(const WorldBatch& batch) {
  const WorldSpec& spec = batch.spec();
  const GridShape s = spec.shape;
  nlohmann::json params = nlohmann::json::object();
  for (const auto& [name, value] : family_param_values(spec)) params[name] = value;
  nlohmann::json doc;
  doc["format"] = "aerobatch.worlds/1";
  doc["shape"] = {batch.size(), s.nz, s.ny, s.nx};
  doc["dtype"] = "float32";
  doc["layout"] = "[env][z][y][x], C order; voxel (i,j,k) centred at origin + resolution*(i,j,k)";
  doc["units"] = "m";
  doc["sign"] = "positive in free space, negative inside obstacles, distance to voxel faces";
  doc["cap_m"] = esdf_cap_m(s, spec.resolution_m);
  doc["outside"] =
      "nothing outside the grid is an obstacle; queries clamp to the voxel centres' box";
  nlohmann::json envs = nlohmann::json::array();
  for (const WorldInfo& w : batch.info()) {
    nlohmann::json e;
    e["index"] = w.index;
    e["family"] = family_name(spec.family);
    e["seed"] = spec.seed;
    e["resolution"] = spec.resolution_m;
    e["origin"] = vec_json(spec.origin_m);
    e["dims"] = {s.nx, s.ny, s.nz};
    e["start"] = vec_json(w.scenario.start_m);
    e["goal"] = vec_json(w.scenario.goal_m);
    e["clearance"] = spec.clearance_m;
    e["free_voxels"] = w.free_voxels;
    e["free_volume_m3"] = w.free_volume_m3;
    e["params"] = params;
    envs.push_back(std::move(e));
  }
  doc["envs"] = std::move(envs);
  return doc.dump(1);
}

void export_worlds(const WorldBatch& batch, const std::string& npy_path) {
  if (metadata_path_for(npy_path) == npy_path)
    throw std::invalid_argument("export_worlds: " + npy_path + " is also its metadata path");
  const GridShape s = batch.shape();
  AtomicFileSet files;
  const std::string npy_tmp = files.temp_path_for(npy_path);
  const std::string json_tmp = files.temp_path_for(metadata_path_for(npy_path));
  const std::vector<float> esdf = batch.esdf().to_host();
  write_npy(npy_tmp, NpyDtype::kFloat32, {batch.size(), s.nz, s.ny, s.nx}, esdf.data());
  std::ofstream json(json_tmp);
  json << world_metadata_json(batch) << "\n";
  json.close();
  if (!json) throw std::runtime_error("could not write " + json_tmp);
  files.commit();
}

}  // namespace aerobatch
