// The plane-runs CUDA signed EDT (detail::signed_edt_plane_runs_cuda; bitwise equal to the
// portable passes on a GPU run): one block per world, no cluster. It rests on what the cluster
// kernel's phases showed (bench/RESULTS.md, 2026-12-24): a forest world's 24 z-planes hold 1 to 7
// distinct occupancies (below the tops every plane repeats the one under it), so passes 1 and 2
// run on those planes only, and a third of the cluster's blocks sat waiting for the columns of
// planes that other blocks computed. Here a block holds the passes of all its world's computed
// planes at once, and pass 3 reads each z-column through the map from plane to slot, so no plane
// is copied or exchanged:
//   1. the world's occupancy, read once as 16-byte words, becomes one bit a voxel for every plane
//      (nz x 800 B at 80 x 80), and the planes whose bits differ from the plane below are marked
//      computed;
//   2. pass 1 (x) of every computed plane from its row bits (a thread a row), into its slot;
//   3. pass 2 (y) on quads of x-neighbours as int16 halves, in place: each lane holds its results
//      until the whole plane has been read;
//   4. pass 3 (z) on quads: the outward search of a z-column whose entries are its slots, with the
//      column's floors over the slots, straight to the world's field as 16-byte stores; a plane
//      that repeats the one below it with a settled entry stores the same metres again.
// A world with more computed planes than the block has slots (kernels/esdf/plane_runs.h) is left
// to a later pass: the block appends its index to a list, and the host runs the same kernel at
// one block an SM (more slots) on the listed worlds, then the cluster kernel on what is left.
//
// Shared memory, one world: slots [slot][y][x] (uint16, EdtPair16's encoding once pass 1 wrote
// them), the bit planes [z][bit_words] (then pass 3's distance table), plane z's slot offset and
// the computed-plane mask.
#include <cuda_runtime.h>

#include <string>

#include "envs/edt_plane_passes.cuh"
#include "envs/esdf.h"
#include "host/cuda_check.h"
#include "host/device_info.h"
#include "kernels/esdf/plane_runs.h"

namespace aerobatch {

namespace {

using edt_passes::pack_metres;
using edt_passes::SignedMetres;
using plane_runs::kThreads;
using plane_runs::RunsLayout;
using Quad = PackedWords<2>;  // 4 x-neighbours as int16 halves

constexpr int kWarps = kThreads / 32;
constexpr int kLoadsInFlight = 8;  // 16-byte occupancy words a thread loads before storing any

// kRowWords: the 32-bit words of a row, ceil(nx / 32). kMinBlocks: the blocks an SM the
// registers must admit (the layout's shared memory was sized for as many).
template <int kRowWords, int kMinBlocks>
__global__ void __launch_bounds__(kThreads, kMinBlocks)
    plane_runs_edt_kernel(const uint8_t* __restrict__ occupancy, float* __restrict__ esdf,
                          GridShape s, RunsLayout layout, float resolution_m, float cap_m,
                          const int32_t* __restrict__ env_list, int32_t* __restrict__ overflow) {
  extern __shared__ __align__(16) uint8_t smem[];
  uint16_t* slots = reinterpret_cast<uint16_t*>(smem);
  uint32_t* bits = reinterpret_cast<uint32_t*>(smem + layout.bits_offset);
  int32_t* slot_offset = reinterpret_cast<int32_t*>(smem + layout.slot_offsets);  // [z]
  uint32_t* differing = reinterpret_cast<uint32_t*>(slot_offset + plane_runs::kMaxPlanes);
  const int64_t env = env_list ? int64_t(env_list[blockIdx.x]) : int64_t(blockIdx.x);
  const int plane = s.nx * s.ny, lane = threadIdx.x & 31, warp = threadIdx.x >> 5;
  const int32_t no_seed = s.no_seed_squared();
  if (threadIdx.x == 0) *differing = 0u;

  // 1. The occupancy as bits: 16 voxels a thread and load, kLoadsInFlight loads in flight
  // before any is stored; (z, word) stepped by carries rather than a division per word.
  {
    const uint4* from = reinterpret_cast<const uint4*>(occupancy + env * s.voxels());
    uint16_t* chunks = reinterpret_cast<uint16_t*>(bits);
    const int units = plane / 16, total = s.nz * units, chunk_stride = 2 * layout.bit_words;
    const int dz = kThreads / units, di = kThreads - dz * units;
    int z = int(threadIdx.x) / units, i = int(threadIdx.x) - z * units;
    for (int first = int(threadIdx.x); first < total; first += kLoadsInFlight * kThreads) {
      uint4 v[kLoadsInFlight];
      int at[kLoadsInFlight];
#pragma unroll
      for (int k = 0; k < kLoadsInFlight; ++k) {
        at[k] = z < s.nz ? z * chunk_stride + i : -1;
        if (z < s.nz) v[k] = __ldg(from + (first + k * kThreads));
        z += dz, i += di;
        if (i >= units) i -= units, ++z;
      }
#pragma unroll
      for (int k = 0; k < kLoadsInFlight; ++k)
        if (at[k] >= 0)
          chunks[at[k]] = uint16_t(plane_runs::nonzero_bits16(v[k].x, v[k].y, v[k].z, v[k].w));
    }
  }
  __syncthreads();
  // planes whose bits differ from the plane below; the last word's bits past the plane ignored
  {
    const int words = (plane + 31) / 32;
    const uint32_t last_mask = bits_below(plane - 32 * (words - 1));
    uint32_t mine = 0;
    for (int f = threadIdx.x; f < (s.nz - 1) * words; f += kThreads) {
      const int z = 1 + f / words, j = f - (z - 1) * words;
      const uint32_t a = bits[z * layout.bit_words + j], b = bits[(z - 1) * layout.bit_words + j];
      if ((a ^ b) & (j == words - 1 ? last_mask : ~0u)) mine |= 1u << z;
    }
    mine = __reduce_or_sync(0xFFFFFFFFu, mine);
    if (lane == 0 && mine != 0) atomicOr(differing, mine);
  }
  __syncthreads();
  const uint32_t computed = *differing | 1u;
  const int n_computed = popc32(computed);
  if (n_computed > layout.slots) {  // the same on every thread: a later pass's world
    if (threadIdx.x == 0) overflow[1 + atomicAdd(overflow, 1)] = int32_t(env);
    return;
  }

  // 2. Pass 1 along x, a thread per row of each computed plane (plane_runs::row_pass), into the
  // plane's slot as pairs of entries.
  for (int r = threadIdx.x; r < n_computed * s.ny; r += kThreads) {
    const int slot = r / s.ny, y = r - slot * s.ny;
    const uint32_t* plane_bits = bits + nth_set_bit32(computed, slot) * layout.bit_words;
    uint32_t occ_bits[kRowWords];
#pragma unroll
    for (int w = 0; w < kRowWords; ++w)
      occ_bits[w] =
          plane_runs::bits_from(plane_bits, y * s.nx + 32 * w) & bits_below(s.nx - 32 * w);
    uint32_t* row = reinterpret_cast<uint32_t*>(slots + slot * plane + y * s.nx);
    uint32_t even = 0;  // the entry of the pair's even x, stored with the odd one (nx is even)
    plane_runs::row_pass<kRowWords>(occ_bits, s.nx, no_seed, [&](int x, int32_t d2, bool occ) {
      const uint32_t e = EdtPair16::encode(d2, occ);
      if (x & 1)
        row[x >> 1] = even | (e << 16);
      else
        even = e;
    });
  }
  __syncthreads();
  // The bit planes are read: their space takes pass 3's table. Plane z's slot, in quads.
  float* table = reinterpret_cast<float*>(bits);
  for (int v = threadIdx.x; v < edt_passes::kDistanceTable; v += kThreads)
    table[v] = signed_distance_m(v, false, no_seed, resolution_m, cap_m);
  const int quads = plane / plane_runs::kQuad;
  if (int(threadIdx.x) < s.nz)
    slot_offset[threadIdx.x] = plane_runs::slot_of(computed, int(threadIdx.x)) * quads;

  // 3. Pass 2 along y on quads, a warp per tile of 4 quads x 8 rows, in place: every lane's
  // results for the plane are held until the block has read all of it.
  {
    const int packs = s.nx / plane_runs::kQuad;
    const int tiles_x = (packs + plane_runs::kQuadTileX - 1) / plane_runs::kQuadTileX;
    const int tiles =
        tiles_x * ((s.ny + plane_runs::kQuadTileRows - 1) / plane_runs::kQuadTileRows);
    for (int slot = 0; slot < n_computed; ++slot) {
      Quad* p = reinterpret_cast<Quad*>(slots + slot * plane);
      Quad result[plane_runs::kPass2Units];
      int at[plane_runs::kPass2Units];
#pragma unroll
      for (int k = 0; k < plane_runs::kPass2Units; ++k) {
        const int t = warp + k * kWarps, ty = t / tiles_x;
        const int px = (t - ty * tiles_x) * plane_runs::kQuadTileX + lane % plane_runs::kQuadTileX;
        const int y = ty * plane_runs::kQuadTileRows + lane / plane_runs::kQuadTileX;
        at[k] = t < tiles && px < packs && y < s.ny ? y * packs + px : -1;
        if (at[k] < 0) continue;
        const Quad* column = p + px;
        const Quad own = column[y * packs];
        const Quad best =
            packed_line_search<2>([&](int q) { return column[q]; }, own, y, s.ny, packs);
#pragma unroll
        for (int i = 0; i < 2; ++i)  // an occupied half's value inverted
          result[k].w[i] = best.w[i] ^ EdtPair16::class_mask(own.w[i]);
      }
      __syncthreads();  // the plane is read (and, the first time, the table and offsets written)
#pragma unroll
      for (int k = 0; k < plane_runs::kPass2Units; ++k)
        if (at[k] >= 0) p[at[k]] = result[k];
    }
  }
  __syncthreads();

  // 4. Pass 3 along z on quads: the z-column of quad q reads plane z's entry from its slot.
  const Quad* all = reinterpret_cast<const Quad*>(slots);
  const SignedMetres to_m{table, no_seed, resolution_m, cap_m};
  float* out = esdf + env * s.voxels();
  for (int q = threadIdx.x; q < quads; q += kThreads) {
    const PackedFloors<2> floors =
        packed_line_floors<2>([&](int slot) { return all[slot * quads + q]; }, n_computed, 1);
    const auto line = [&](int z) { return all[slot_offset[z] + q]; };
    float* dst = out + plane_runs::kQuad * q;
    // A settled entry's search returns its own values wherever it lies (packed_search_settled),
    // so a plane whose entry equals the plane below's, settled, has that plane's metres: most of
    // a run of repeated planes stores them again without a search or a table read.
    Quad last = {{0u, 0u}};  // the plane below's entry (none yet: last_settled is false)
    bool last_settled = false;
    float4 m4 = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
    for (int z = 0; z < s.nz; ++z, dst += plane) {
      const Quad own = line(z);
      if (!(last_settled && own.w[0] == last.w[0] && own.w[1] == last.w[1])) {
        last = own;
        last_settled = packed_search_settled<2>(own, floors);
        const Quad best = packed_line_search<2>(line, own, z, s.nz, 1, floors);
        float m[4];
        pack_metres<2, true>(best, own, to_m, m);
        m4 = make_float4(m[0], m[1], m[2], m[3]);
      }
      *reinterpret_cast<float4*>(dst) = m4;
    }
  }
}

template <int kRowWords>
auto runs_kernel_for(int blocks_per_sm) {
  return blocks_per_sm == 2 ? plane_runs_edt_kernel<kRowWords, 2>
                            : plane_runs_edt_kernel<kRowWords, 1>;
}

}  // namespace

namespace detail {

RunsLayout plane_runs_layout(GridShape shape, const RunsVariant& v) {
  const DeviceInfo& d = device_info();
  if (!d.present || d.compute_major < 9 || v.blocks_per_sm < 1) return RunsLayout{};
  const size_t per_block = size_t(d.shared_per_multiprocessor) / size_t(v.blocks_per_sm) -
                           size_t(d.reserved_shared_per_block);
  return plane_runs::runs_layout(shape, std::min(per_block, size_t(d.max_shared_per_block_optin)),
                                 v.max_slots);
}

bool plane_runs_edt_supported(GridShape shape, const RunsVariant& v) {
  return plane_runs_layout(shape, v).slots > 0 && fused_cluster_edt_supported(shape);
}

namespace {

// The kernel for `layout`'s grid and `blocks_per_sm`, its shared memory limit raised to the
// layout's.
auto runs_kernel(GridShape shape, const RunsLayout& layout, int blocks_per_sm) {
  const auto kernel = [&] {
    switch ((shape.nx + 31) / 32) {
      case 1: return runs_kernel_for<1>(blocks_per_sm);
      case 2: return runs_kernel_for<2>(blocks_per_sm);
      case 3: return runs_kernel_for<3>(blocks_per_sm);
      default: return runs_kernel_for<4>(blocks_per_sm);
    }
  }();
  AEROBATCH_CUDA_CHECK(
      cudaFuncSetAttribute(kernel, cudaFuncAttributeMaxDynamicSharedMemorySize, int(layout.bytes)));
  return kernel;
}

// Device memory from the stream-ordered pool (no device-wide synchronisation to free it),
// released however the call ends.
struct PooledInts {
  int32_t* p = nullptr;
  explicit PooledInts(size_t n) {
    AEROBATCH_CUDA_CHECK(cudaMallocAsync(&p, n * sizeof(int32_t), 0));
  }
  ~PooledInts() { (void)cudaFreeAsync(p, 0); }
  PooledInts(const PooledInts&) = delete;
  PooledInts& operator=(const PooledInts&) = delete;
};

}  // namespace

void signed_edt_plane_runs_cuda(const uint8_t* occupancy, float* esdf, int64_t n_envs,
                                GridShape shape, float resolution_m, const RunsVariant& v,
                                RunsCounts* counts) {
  if (v.blocks_per_sm != 1 && v.blocks_per_sm != 2)
    throw std::invalid_argument("signed_edt_plane_runs_cuda: blocks_per_sm " +
                                std::to_string(v.blocks_per_sm) + " is not 1 or 2");
  if (v.max_slots < 0)
    throw std::invalid_argument("signed_edt_plane_runs_cuda: max_slots " +
                                std::to_string(v.max_slots) + " is negative");
  if (reinterpret_cast<uintptr_t>(esdf) % 16 != 0 ||
      reinterpret_cast<uintptr_t>(occupancy) % 16 != 0)
    throw std::invalid_argument(
        "signed_edt_plane_runs_cuda: the occupancy and the ESDF must be 16-byte aligned (16-byte "
        "loads and stores)");
  const RunsLayout layout = plane_runs_layout(shape, v);
  if (layout.slots <= 0 || !fused_cluster_edt_supported(shape) || n_envs > int64_t(INT32_MAX))
    throw std::invalid_argument(
        "signed_edt_plane_runs_cuda: grid or batch outside the plane-runs kernel");
  if (counts) *counts = RunsCounts{};
  if (n_envs <= 0) return;
  // the second pass: one block an SM, for the worlds with more computed planes than the first
  // pass's slots, where that form has more
  RunsVariant wide = v;
  wide.blocks_per_sm = 1;
  const RunsLayout wide_layout = plane_runs_layout(shape, wide);
  const bool second = v.second_pass && v.blocks_per_sm == 2 && wide_layout.slots > layout.slots;
  // lists: [0] a count, [1 ..] world indices; the first pass's leftovers, then the second's
  const size_t list = size_t(n_envs) + 1;
  PooledInts lists(2 * list);
  int32_t* first_left = lists.p;
  int32_t* second_left = lists.p + list;
  AEROBATCH_CUDA_CHECK(cudaMemsetAsync(first_left, 0, sizeof(int32_t), 0));
  if (second) AEROBATCH_CUDA_CHECK(cudaMemsetAsync(second_left, 0, sizeof(int32_t), 0));
  const float cap_m = esdf_cap_m(shape, resolution_m);
  runs_kernel(shape, layout, v.blocks_per_sm)<<<unsigned(n_envs), kThreads, layout.bytes>>>(
      occupancy, esdf, shape, layout, resolution_m, cap_m, nullptr, first_left);
  AEROBATCH_CUDA_CHECK_LAUNCH();
  int32_t left = 0;  // a synchronisation after each pass: how many worlds the next one takes
  AEROBATCH_CUDA_CHECK(cudaMemcpy(&left, first_left, sizeof(int32_t), cudaMemcpyDeviceToHost));
  const int32_t* leftovers = first_left + 1;
  if (left > 0 && second) {
    if (counts) counts->one_an_sm = left;
    runs_kernel(shape, wide_layout, 1)<<<unsigned(left), kThreads, wide_layout.bytes>>>(
        occupancy, esdf, shape, wide_layout, resolution_m, cap_m, leftovers, second_left);
    AEROBATCH_CUDA_CHECK_LAUNCH();
    AEROBATCH_CUDA_CHECK(cudaMemcpy(&left, second_left, sizeof(int32_t), cudaMemcpyDeviceToHost));
    leftovers = second_left + 1;
  }
  if (left > 0)  // their order does not matter: each world's field is its own
    signed_edt_fused_cluster_cuda(occupancy, esdf, left, shape, resolution_m,
                                  cluster_default_variant(shape), leftovers);
  if (counts) counts->cluster = left;
}

}  // namespace detail
}  // namespace aerobatch
