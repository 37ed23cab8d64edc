// WorldBatch: N worlds of one grid shape, owned on one backend. Truth tensors (occupancy and the
// signed ESDF) live in device memory in env-major C order; per-env metadata lives on the host.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "envs/families/family.h"
#include "envs/families/params.h"
#include "host/backend.h"
#include "host/buffer.h"
#include "kernels/esdf/grid.h"

namespace aerobatch {

struct WorldInfo {
  uint64_t index = 0;  // the world's number within its family and seed
  Scenario scenario;   // start and goal, metres, world frame
  int64_t free_voxels = 0;
  double free_volume_m3 = 0.0;  // free voxels times the voxel volume
};

struct GenerateTiming {
  double occupancy_ms = 0.0, edt_ms = 0.0, metadata_ms = 0.0;
};

class WorldBatch {
 public:
  // Worlds first .. first + count - 1 of `spec`: occupancy for the whole batch in one launch, then
  // the batched signed EDT. Throws InputError for a spec out of range or a batch that cannot fit.
  static WorldBatch generate(Backend backend, const WorldSpec& spec, uint64_t first, int64_t count,
                             GenerateTiming* timing = nullptr);

  Backend backend() const { return backend_; }
  const WorldSpec& spec() const { return spec_; }
  int64_t size() const { return int64_t(info_.size()); }
  GridShape shape() const { return spec_.shape; }
  const Buffer<uint8_t>& occupancy() const { return occupancy_; }  // (N, nz, ny, nx), 1 = occupied
  const Buffer<float>& esdf() const { return esdf_; }              // (N, nz, ny, nx), metres
  const std::vector<WorldInfo>& info() const { return info_; }
  EsdfBatchView view() const;

  // Device bytes a world of this shape holds (occupancy and ESDF) plus the EDT's scratch.
  static uint64_t bytes_per_world(GridShape shape);

 private:
  Backend backend_ = Backend::kCpu;
  WorldSpec spec_;
  Buffer<uint8_t> occupancy_;
  Buffer<float> esdf_;
  std::vector<WorldInfo> info_;
};

// Throws InputError naming the field ("dims", "resolution", a family parameter...) when `spec`
// cannot be built: a grid too small for the family's scenario, a parameter out of its range.
void validate_world_spec(const WorldSpec& spec);

// Occupancy of worlds first .. first + count - 1 into `occupancy` (count * voxels bytes on
// `backend`), one launch for the whole batch.
void generate_occupancy(Backend backend, const WorldSpec& spec, uint64_t first, int64_t count,
                        uint8_t* occupancy);

// Free voxels per env of an occupancy batch (integers: exact and order-independent).
std::vector<int64_t> count_free_voxels(Backend backend, const uint8_t* occupancy, int64_t n_envs,
                                       GridShape shape);

}  // namespace aerobatch
