#include "envs/world_batch.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "envs/esdf.h"
#include "host/error.h"
#include "host/memory.h"
#include "host/parallel_for.h"
#include "host/timer.h"

namespace aerobatch {

namespace {

// Generation takes kChunk neighbouring voxels of a row a work item: their bytes are stored as one
// 16-byte vector where the chunk is whole and aligned (the per-voxel form stored a byte a thread),
// the scenario is found once a chunk, and the keep-out test runs only on rows that meet a keep-out
// ball (row_meets_keep_out). Each voxel is the same function of the same inputs as
// family_occupied's, so the same bytes. The loops over a chunk run kChunk times, unrolled, with a
// test for the last partial chunk, so that the chunk's values stay in registers on the GPU.
constexpr int32_t kChunk = 16;

// little-endian words in order: the bytes' order in memory on both backends
AB_HD_INLINE void store_chunk(uint8_t* out, const uint8_t* bytes, int32_t n, bool vector) {
  if (vector) {
    uint32_t w[kChunk / 4];
    AB_UNROLL
    for (int32_t q = 0; q < kChunk / 4; ++q)
      w[q] = uint32_t(bytes[4 * q]) | uint32_t(bytes[4 * q + 1]) << 8 |
             uint32_t(bytes[4 * q + 2]) << 16 | uint32_t(bytes[4 * q + 3]) << 24;
#if defined(__CUDA_ARCH__)
    *reinterpret_cast<uint4*>(out) = make_uint4(w[0], w[1], w[2], w[3]);
#else
    std::memcpy(out, w, kChunk);
#endif
  } else {
    AB_UNROLL
    for (int32_t t = 0; t < kChunk; ++t)
      if (t < n) out[t] = bytes[t];
  }
}

// Families without columns (empty, window): a chunk of one row, the world's draws made once.
struct RowChunkBody {
  WorldSpec spec;
  uint64_t first;
  uint8_t* occupancy;
  int32_t chunks;  // per row: ceil(nx / kChunk)
  bool aligned;    // occupancy 16-byte aligned and nx a multiple of kChunk

  AB_HD void operator()(int64_t item) const {
    const GridShape g = spec.shape;
    const int64_t per_env = int64_t(g.nz) * g.ny * chunks;
    const int64_t env = item / per_env;
    const int64_t rest = item - env * per_env;
    const int32_t row = int32_t(rest / chunks), c = int32_t(rest - int64_t(row) * chunks);
    const int32_t k = row / g.ny, j = row - k * g.ny;
    const uint64_t world = first + uint64_t(env);
    const Scenario s = family_scenario(spec, world);
    const int32_t i0 = c * kChunk, n = g.nx - i0 < kChunk ? g.nx - i0 : kChunk;
    const WorldDraws draws = family_world_draws(spec, world);
    const bool test_keep_out = row_meets_keep_out(spec, s, j, k);
    uint8_t bytes[kChunk];
    AB_UNROLL
    for (int32_t t = 0; t < kChunk; ++t)
      bytes[t] = t < n && family_occupied(spec, world, s, i0 + t, j, k, test_keep_out, &draws);
    store_chunk(occupancy + env * g.voxels() + int64_t(row) * g.nx + i0, bytes, n, aligned);
  }
};

// Families with columns (forest, boxes, maze: trees, buildings and walls are vertical): a chunk of
// kChunk neighbouring columns over every plane, each column's family_column evaluated once and kept
// in registers (the draws and divisions that were most of the per-voxel form's work), then the
// family's rule in z for every plane. No table in memory, no second launch.
struct ColumnChunkBody {
  WorldSpec spec;
  uint64_t first;
  uint8_t* occupancy;
  int32_t chunks;
  bool aligned;

  AB_HD void operator()(int64_t item) const {
    const GridShape g = spec.shape;
    const int64_t per_env = int64_t(g.ny) * chunks;
    const int64_t env = item / per_env;
    const int64_t rest = item - env * per_env;
    const int32_t j = int32_t(rest / chunks), c = int32_t(rest - int64_t(j) * chunks);
    const uint64_t world = first + uint64_t(env);
    const Scenario s = family_scenario(spec, world);
    const int32_t i0 = c * kChunk, n = g.nx - i0 < kChunk ? g.nx - i0 : kChunk;
    float column[kChunk];
    AB_UNROLL
    for (int32_t t = 0; t < kChunk; ++t) {
      const Vec3 p = spec.voxel_centre_m(i0 + t, j, 0);  // x and y do not depend on the plane
      column[t] = t < n ? family_column(spec, world, p.x, p.y) : 0.0f;
    }
    uint8_t* out = occupancy + env * g.voxels() + int64_t(j) * g.nx + i0;
    const int64_t plane = int64_t(g.nx) * g.ny;
    for (int32_t k = 0; k < g.nz; ++k, out += plane) {
      const bool test_keep_out = row_meets_keep_out(spec, s, j, k);
      uint8_t bytes[kChunk];
      AB_UNROLL
      for (int32_t t = 0; t < kChunk; ++t)
        bytes[t] =
            t < n && family_occupied_from_column(spec, s, i0 + t, j, k, column[t], test_keep_out);
      store_chunk(out, bytes, n, aligned);
    }
  }
};

struct CountRowBody {
  const uint8_t* occupancy;
  int32_t nx;
  int32_t* row_free;  // (rows)
  AB_HD void operator()(int64_t row) const {
    const uint8_t* r = occupancy + row * nx;
    int32_t n = 0;
    for (int32_t i = 0; i < nx; ++i) n += r[i] == 0 ? 1 : 0;
    row_free[row] = n;
  }
};

struct SumRowsBody {
  const int32_t* row_free;
  int32_t rows_per_env;
  int64_t* env_free;
  AB_HD void operator()(int64_t env) const {
    int64_t n = 0;
    for (int32_t r = 0; r < rows_per_env; ++r) n += row_free[env * rows_per_env + r];
    env_free[env] = n;
  }
};

std::string dims_text(GridShape s) {
  return std::to_string(s.nx) + "," + std::to_string(s.ny) + "," + std::to_string(s.nz);
}

bool finite_positive(float v) { return std::isfinite(v) && v > 0.0f; }

}  // namespace

void validate_world_spec(const WorldSpec& spec) {
  const GridShape s = spec.shape;
  const auto edge_ok = [](int32_t n) { return n >= 2 && n <= kMaxGridEdge; };
  if (!edge_ok(s.nx) || !edge_ok(s.ny) || !edge_ok(s.nz))
    throw InputError("--dims", dims_text(s),
                     "2.." + std::to_string(kMaxGridEdge) + " voxels per axis");
  if (!finite_positive(spec.resolution_m))
    throw InputError("--resolution", number_text(spec.resolution_m),
                     "a finite number > 0 (metres)");
  if (!(std::isfinite(spec.clearance_m) && spec.clearance_m >= 0.0f))
    throw InputError("clearance", number_text(spec.clearance_m), "a finite number >= 0 (metres)");
  // the scenario needs room for its clearance on every axis
  const Vec3 extent = spec.high_m() - spec.low_m();
  const float need = 2.0f * spec.clearance_m;
  if (extent.x < need || extent.y < need || extent.z < need) {
    throw InputError(
        "--dims", dims_text(s) + " at " + number_text(spec.resolution_m) + " m",
        "a grid at least 2 x clearance (" + number_text(need) + " m) wide on every axis");
  }
}

uint64_t WorldBatch::bytes_per_world(GridShape shape) {
  // occupancy (1 B) + ESDF (4 B) + the portable EDT's int32 scratch (4 B), per voxel
  return uint64_t(shape.voxels()) * 9u;
}

void generate_occupancy(Backend backend, const WorldSpec& spec, uint64_t first, int64_t count,
                        uint8_t* occupancy) {
  const GridShape g = spec.shape;
  const int32_t chunks = (g.nx + kChunk - 1) / kChunk;
  const bool aligned = g.nx % kChunk == 0 && reinterpret_cast<uintptr_t>(occupancy) % kChunk == 0;
  if (family_has_columns(spec))
    parallel_for(backend, count * g.ny * chunks,
                 ColumnChunkBody{spec, first, occupancy, chunks, aligned});
  else
    parallel_for(backend, count * g.nz * g.ny * chunks,
                 RowChunkBody{spec, first, occupancy, chunks, aligned});
}

std::vector<int64_t> count_free_voxels(Backend backend, const uint8_t* occupancy, int64_t n_envs,
                                       GridShape shape) {
  const int32_t rows_per_env = shape.nz * shape.ny;
  Buffer<int32_t> row_free(backend, n_envs * rows_per_env);
  Buffer<int64_t> env_free(backend, n_envs);
  parallel_for(backend, n_envs * rows_per_env, CountRowBody{occupancy, shape.nx, row_free.data()});
  parallel_for(backend, n_envs, SumRowsBody{row_free.data(), rows_per_env, env_free.data()});
  return env_free.to_host();
}

WorldBatch WorldBatch::generate(Backend backend, const WorldSpec& spec, uint64_t first,
                                int64_t count, GenerateTiming* timing) {
  validate_world_spec(spec);
  if (count < 1) throw InputError("--count", std::to_string(count), "an integer >= 1");
  // worlds first .. first + count - 1: the last index must not wrap past 2^64 - 1
  if (first > UINT64_MAX - uint64_t(count - 1))
    throw InputError("--first", std::to_string(first) + " with --count " + std::to_string(count),
                     "first + count - 1 <= 18446744073709551615");
  const std::string request =
      "--count " + std::to_string(count) + " --dims " + dims_text(spec.shape);
  require_memory(backend,
                 checked_mul(uint64_t(count), bytes_per_world(spec.shape), "--count", request),
                 "--count", request);

  WorldBatch batch;
  batch.backend_ = backend;
  batch.spec_ = spec;
  const int64_t voxels = count * spec.shape.voxels();
  batch.occupancy_ = Buffer<uint8_t>(backend, voxels);
  batch.esdf_ = Buffer<float>(backend, voxels);

  Timer timer(backend);
  timer.start();
  generate_occupancy(backend, spec, first, count, batch.occupancy_.data());
  const double occupancy_ms = timer.stop_ms();

  timer.start();
  signed_edt(backend, batch.occupancy_.data(), batch.esdf_.data(), count, spec.shape,
             spec.resolution_m);
  const double edt_ms = timer.stop_ms();

  timer.start();
  const std::vector<int64_t> free_voxels =
      count_free_voxels(backend, batch.occupancy_.data(), count, spec.shape);
  const double voxel_m3 = double(spec.resolution_m) * spec.resolution_m * spec.resolution_m;
  batch.info_.resize(size_t(count));
  for (int64_t e = 0; e < count; ++e) {
    WorldInfo& w = batch.info_[size_t(e)];
    w.index = first + uint64_t(e);
    w.scenario = family_scenario(spec, w.index);
    w.free_voxels = free_voxels[size_t(e)];
    w.free_volume_m3 = double(w.free_voxels) * voxel_m3;
  }
  const double metadata_ms = timer.stop_ms();
  if (timing) *timing = {occupancy_ms, edt_ms, metadata_ms};
  return batch;
}

EsdfBatchView WorldBatch::view() const {
  EsdfBatchView v;
  v.distance_m = esdf_.data();
  v.n_envs = size();
  v.shape = spec_.shape;
  v.resolution_m = spec_.resolution_m;
  v.origin_m = spec_.origin_m;
  return v;
}

}  // namespace aerobatch
