#include "envs/esdf.h"

#include <stdexcept>
#include <string>

#include "host/error.h"
#include "host/parallel_for.h"
#include "kernels/esdf/edt_line.h"

namespace aerobatch {

namespace {

// Scratch slots for the envelope passes: enough threads to fill a GPU, few enough that the
// per-slot workspace (two int32 per line position) stays small.
constexpr int64_t kMaxEnvelopeSlots = int64_t(1) << 17;

// Pass 1, along x: one row (env, k, j) per item. Writes the class-relevant squared distance.
struct FirstPassX {
  const uint8_t* occ;
  int32_t* out;  // (n_envs, nz, ny, nx)
  GridShape s;

  AB_HD void operator()(int64_t row) const {
    const int64_t base = row * s.nx;
    edt_first_pass(s.nx, s.no_seed_squared(), ByteLineOccupied{occ + base},
                   Int32LinePut{out + base});
  }
};

// Passes 2 and 3: one line per item, along an axis of `len` positions `stride` apart.
struct EnvelopePass {
  const uint8_t* occ;
  const int32_t* in;
  int32_t* out_int;     // pass 2 writes squared distances here, or
  float* out_metres;    // pass 3 writes the final signed metres here
  uint32_t* workspace;  // (slots, len): the envelope stack
  GridShape s;
  int32_t len;
  int64_t stride;
  int32_t lines_per_plane;  // lines that share one outer index (the plane across the axis)
  int64_t plane_stride;     // elements between consecutive outer indices
  int64_t inner_stride;     // elements between consecutive lines inside one plane
  float resolution_m;
  float cap_m;

  AB_HD void operator()(int64_t line, int64_t slot) const {
    const int64_t outer = line / lines_per_plane;
    const int64_t inner = line - outer * lines_per_plane;
    const int64_t base = outer * plane_stride + inner * inner_stride;
    const uint8_t* o = occ + base;
    const int32_t* v = in + base;
    const int64_t st = stride;
    const int32_t no_seed = s.no_seed_squared();
    const float res = resolution_m, cap = cap_m;
    int32_t* oi = out_int ? out_int + base : nullptr;
    float* om = out_metres ? out_metres + base : nullptr;
    edt_envelope_pass_by_runs(
        len, no_seed, [&](int32_t p) { return o[p * st] != 0; },
        [&](int32_t p) { return v[p * st]; }, workspace + slot * int64_t(len), 1,
        [&](int32_t u, bool occupied, int32_t value) {
          if (oi)
            oi[u * st] = value;
          else
            om[u * st] = signed_distance_m(value, occupied, no_seed, res, cap);
        });
  }
};

void check_shape(GridShape shape, float resolution_m) {
  const auto edge_ok = [](int32_t n) { return n >= 1 && n <= kMaxGridEdge; };
  if (!edge_ok(shape.nx) || !edge_ok(shape.ny) || !edge_ok(shape.nz)) {
    throw InputError(
        "dims",
        std::to_string(shape.nx) + "," + std::to_string(shape.ny) + "," + std::to_string(shape.nz),
        "1.." + std::to_string(kMaxGridEdge) + " voxels per axis");
  }
  if (!(resolution_m > 0.0f) || !(resolution_m < 1e30f)) {
    throw InputError("resolution", number_text(resolution_m), "a finite number > 0 (metres)");
  }
}

void signed_edt_portable(Backend backend, const uint8_t* occupancy, float* esdf, int64_t n_envs,
                         GridShape s, float resolution_m) {
  const int64_t voxels = n_envs * s.voxels();
  // pass 1 writes into the output tensor's memory as int32 (same size), pass 2 into one scratch
  // tensor, pass 3 back into the output as metres: one scratch tensor in all.
  int32_t* pass1 = reinterpret_cast<int32_t*>(esdf);
  Buffer<int32_t> pass2(backend, voxels);
  const float cap_m = esdf_cap_m(s, resolution_m);

  parallel_for(backend, n_envs * s.nz * s.ny, FirstPassX{occupancy, pass1, s});

  const int32_t max_len = s.ny > s.nz ? s.ny : s.nz;
  const int64_t lines_y = n_envs * s.nz * s.nx, lines_z = n_envs * s.ny * s.nx;
  const int64_t slots =
      slot_count(backend, lines_y > lines_z ? lines_y : lines_z, kMaxEnvelopeSlots);
  Buffer<uint32_t> workspace(backend, slots * max_len);

  // pass 2, along y: lines indexed by (env, k) planes of nx lines
  EnvelopePass along_y{occupancy, pass1,        pass2.data(), nullptr, workspace.data(),
                       s,         s.ny,         s.nx,         s.nx,    int64_t(s.ny) * s.nx,
                       1,         resolution_m, cap_m};
  parallel_for_slots(backend, lines_y, kMaxEnvelopeSlots, along_y);

  // pass 3, along z: lines indexed by env planes of ny * nx lines
  EnvelopePass along_z{occupancy,
                       pass2.data(),
                       nullptr,
                       esdf,
                       workspace.data(),
                       s,
                       s.nz,
                       int64_t(s.ny) * s.nx,
                       s.ny * s.nx,
                       s.voxels(),
                       1,
                       resolution_m,
                       cap_m};
  parallel_for_slots(backend, lines_z, kMaxEnvelopeSlots, along_z);
  detail::backend_synchronize(backend);
}

}  // namespace

#if AEROBATCH_WITH_CUDA
bool fused_edt_supported(GridShape shape) { return detail::fused_slab_edt_supported(shape); }
bool fused_runs_edt_supported(GridShape shape, const uint8_t* occupancy, const float* esdf) {
  return reinterpret_cast<uintptr_t>(occupancy) % 16 == 0 &&
         reinterpret_cast<uintptr_t>(esdf) % 16 == 0 && detail::plane_runs_edt_supported(shape);
}
#else
bool fused_edt_supported(GridShape) { return false; }
bool fused_cluster_edt_supported(GridShape) { return false; }
bool fused_runs_edt_supported(GridShape, const uint8_t*, const float*) { return false; }
#endif

void signed_edt(Backend backend, const uint8_t* occupancy, float* esdf, int64_t n_envs,
                GridShape shape, float resolution_m, EdtMethod method) {
  check_shape(shape, resolution_m);
  if (n_envs <= 0) return;
  const bool wants_fused = method == EdtMethod::kFused || method == EdtMethod::kFusedCluster ||
                           method == EdtMethod::kFusedRuns;
  if (wants_fused && backend != Backend::kCuda)
    throw std::invalid_argument("signed_edt: a fused method needs the cuda backend");
  if (method == EdtMethod::kFused && !fused_edt_supported(shape))
    throw std::invalid_argument("signed_edt: the fused method does not support this grid");
  if (method == EdtMethod::kFusedCluster && !fused_cluster_edt_supported(shape))
    throw std::invalid_argument("signed_edt: the cluster method does not support this grid");
  if (method == EdtMethod::kFusedRuns && !fused_runs_edt_supported(shape, occupancy, esdf))
    throw std::invalid_argument(
        "signed_edt: the plane-runs method does not support this grid or these buffers' alignment");
#if AEROBATCH_WITH_CUDA
  if (method == EdtMethod::kFusedRuns) {
    detail::signed_edt_plane_runs_cuda(occupancy, esdf, n_envs, shape, resolution_m);
    return;
  }
  if (method == EdtMethod::kFusedCluster) {
    detail::signed_edt_fused_cluster_cuda(occupancy, esdf, n_envs, shape, resolution_m,
                                          detail::cluster_default_variant(shape));
    return;
  }
  // kAuto: the plane-runs kernel where the grid, device and buffers allow it, else the cluster
  // kernel (2.9x faster than the slab kernel on an H200, bitwise equal: bench/RESULTS.md), else
  // the slab kernel, else portable
  if (backend == Backend::kCuda && method == EdtMethod::kAuto &&
      fused_runs_edt_supported(shape, occupancy, esdf)) {
    detail::signed_edt_plane_runs_cuda(occupancy, esdf, n_envs, shape, resolution_m);
    return;
  }
  if (backend == Backend::kCuda && method == EdtMethod::kAuto &&
      fused_cluster_edt_supported(shape)) {
    detail::signed_edt_fused_cluster_cuda(occupancy, esdf, n_envs, shape, resolution_m,
                                          detail::cluster_default_variant(shape));
    return;
  }
  if (backend == Backend::kCuda && method != EdtMethod::kPortable && fused_edt_supported(shape)) {
    detail::signed_edt_fused_slab_cuda(occupancy, esdf, n_envs, shape, resolution_m);
    return;
  }
#endif
  if (backend == Backend::kCpu && method == EdtMethod::kAuto &&
      detail::plane_runs_cpu_takes(shape, n_envs)) {
    detail::signed_edt_plane_runs_cpu(occupancy, esdf, n_envs, shape, resolution_m);
    return;
  }
  signed_edt_portable(backend, occupancy, esdf, n_envs, shape, resolution_m);
}

}  // namespace aerobatch
