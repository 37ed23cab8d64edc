// The plane-runs signed EDT on the CPU (EdtMethod::kAuto's CPU form where a batch has a world a
// thread or more): the CUDA plane-runs kernel's idea (envs/esdf_runs.cu) with the portable
// passes' line functions. A world's z-planes whose occupancy repeats the plane below (a forest
// or a maze below its tops) share that plane's passes 1 and 2, so those passes run on the
// computed planes only, into one slot each, and pass 3 reads each z-column through the map from
// plane to slot. Passes 1 and 2 are the exact integer ones of kernels/esdf/edt_line.h, pass 3 an
// exact outward search, so the field is the portable passes' bit for bit (tests/test_edt.cpp).
#include <stdexcept>
#include <vector>

#include "envs/esdf.h"
#include "host/parallel_for.h"
#include "kernels/esdf/edt_line.h"
#include "kernels/esdf/plane_runs.h"

namespace aerobatch::detail {

namespace {

// One world a call, its scratch a slot's: up to nz planes of pass 2's squared distances, and a
// y-line and an envelope stack for pass 2.
struct PlaneRunsWorld {
  const uint8_t* occupancy;
  float* esdf;
  int32_t* slots;    // (threads, nz, ny, nx)
  int32_t* lines;    // (threads, ny)
  uint32_t* stacks;  // (threads, ny)
  GridShape s;
  float resolution_m, cap_m;

  AB_HD void operator()(int64_t env, int64_t slot) const {
    const int32_t nx = s.nx, ny = s.ny, nz = s.nz, no_seed = s.no_seed_squared();
    const int64_t plane = int64_t(nx) * ny;
    const uint8_t* occ = occupancy + env * s.voxels();
    float* out = esdf + env * s.voxels();
    int32_t* planes = slots + slot * nz * plane;
    int32_t* line = lines + slot * ny;
    uint32_t* stack = stacks + slot * ny;
    // plane z is computed where its classes differ from the plane below's
    uint32_t computed = 1u;
    for (int32_t z = 1; z < nz; ++z)
      for (int64_t i = 0; i < plane; ++i)
        if ((occ[z * plane + i] != 0) != (occ[(z - 1) * plane + i] != 0)) {
          computed |= 1u << z;
          break;
        }
    // passes 1 (rows) and 2 (columns) of each computed plane, into its slot
    for (int32_t z = 0, k = 0; z < nz; ++z) {
      if (((computed >> z) & 1u) == 0) continue;
      const uint8_t* o = occ + z * plane;
      int32_t* p = planes + int64_t(k++) * plane;
      for (int32_t y = 0; y < ny; ++y)
        edt_first_pass(nx, no_seed, ByteLineOccupied{o + int64_t(y) * nx},
                       Int32LinePut{p + int64_t(y) * nx});
      for (int32_t x = 0; x < nx; ++x) {
        for (int32_t y = 0; y < ny; ++y) line[y] = p[int64_t(y) * nx + x];
        edt_envelope_pass_by_runs(
            ny, no_seed, [&](int32_t y) { return o[int64_t(y) * nx + x] != 0; },
            [&](int32_t y) { return line[y]; }, stack, 1,
            [&](int32_t y, bool, int32_t v) { p[int64_t(y) * nx + x] = v; });
      }
    }
    // pass 3 along z, plane z's values from its slot: an outward search per voxel, stopped once
    // k^2 plus the column's floor for the voxel's class reaches the best value so far (the GPU
    // kernel's rule, envs/esdf_runs.cu; probes past an end are clamped to it). On a column whose
    // field barely varies, as most of a forest's do, the first step ends it.
    int64_t offset[plane_runs::kMaxPlanes];
    for (int32_t z = 0; z < nz; ++z) offset[z] = int64_t(plane_runs::slot_of(computed, z)) * plane;
    int32_t f[plane_runs::kMaxPlanes];
    bool occupied[plane_runs::kMaxPlanes];
    for (int64_t i = 0; i < plane; ++i) {
      // the lowest value a voxel of each class reads anywhere in the column (seeds read 0)
      int32_t floor_free = no_seed, floor_occupied = no_seed;
      for (int32_t z = 0; z < nz; ++z) {
        occupied[z] = occ[z * plane + i] != 0;
        f[z] = planes[offset[z] + i];
        if (occupied[z]) {
          floor_free = 0;
          floor_occupied = f[z] < floor_occupied ? f[z] : floor_occupied;
        } else {
          floor_occupied = 0;
          floor_free = f[z] < floor_free ? f[z] : floor_free;
        }
      }
      for (int32_t z = 0; z < nz; ++z) {
        const bool cls = occupied[z];
        const int32_t floor = cls ? floor_occupied : floor_free;
        const auto read = [&](int32_t p) { return occupied[p] == cls ? f[p] : 0; };
        int32_t best = f[z];
        const int32_t reach = z > nz - 1 - z ? z : nz - 1 - z;
        for (int32_t k = 1; k <= reach && best - floor > k * k; ++k) {
          const int32_t below = read(z - k > 0 ? z - k : 0) + k * k;
          const int32_t above = read(z + k < nz - 1 ? z + k : nz - 1) + k * k;
          best = below < best ? below : best;
          best = above < best ? above : best;
        }
        out[z * plane + i] = signed_distance_m(best, cls, no_seed, resolution_m, cap_m);
      }
    }
  }
};

}  // namespace

bool plane_runs_cpu_takes(GridShape shape, int64_t n_envs) {
  return shape.nz <= plane_runs::kMaxPlanes && n_envs >= omp_thread_count();
}

void signed_edt_plane_runs_cpu(const uint8_t* occupancy, float* esdf, int64_t n_envs,
                               GridShape shape, float resolution_m) {
  if (shape.nz > plane_runs::kMaxPlanes)
    throw std::invalid_argument("signed_edt_plane_runs_cpu: more than 32 z-planes");
  const int64_t threads = slot_count(Backend::kCpu, n_envs, 0);
  const int64_t plane = int64_t(shape.nx) * shape.ny;
  std::vector<int32_t> slots(size_t(threads * shape.nz * plane)), lines(size_t(threads * shape.ny));
  std::vector<uint32_t> stacks(size_t(threads * shape.ny));
  parallel_for_slots(Backend::kCpu, n_envs, threads,
                     PlaneRunsWorld{occupancy, esdf, slots.data(), lines.data(), stacks.data(),
                                    shape, resolution_m, esdf_cap_m(shape, resolution_m)});
}

}  // namespace aerobatch::detail
