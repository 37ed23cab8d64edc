// The fused CUDA signed EDT, slab form (EdtMethod::kFused, the default on CUDA while the cluster
// form awaits its first GPU verification): one kernel, each block owns one x-slab of one world in
// shared memory and runs all three 1-D passes there; device memory sees one read of the occupancy
// (served from L2 for the world's other slabs) and one write of the float ESDF.
//
// Per block, shared memory holds
//   pass1 (uint8,  [z][y][w]): bit 7 = occupied, bits 0-6 = distance along x to the nearest
//                              voxel of the other class (kNoSeed1 where the row has none);
//   pass2 (uint16, [z][y][w]): squared distance in the (x, y) plane, clamped to no_seed;
//   workspace (uint32, [position][thread]): Meijster's envelope stack, apex | start << 16,
//                              thread-fastest so lanes never share a bank.
// Pass 3 (along z) writes float metres straight to device memory: consecutive threads take
// consecutive x, so the stores coalesce. The integers are the same as the portable passes', so
// the floats are bit-identical (tests/test_gpu_equivalence.cpp; checked on an H100).
// Measured at 72x the memory floor: latency-bound (see bench/RESULTS.md, v1).
#include <cuda_runtime.h>

#include <algorithm>

#include "envs/esdf.h"
#include "host/cuda_check.h"
#include "host/device_info.h"
#include "kernels/esdf/edt_line.h"

namespace aerobatch {

namespace {

constexpr int kThreads = 256;
constexpr int kMaxRowWords = 4;       // rows of up to 128 voxels as a 128-bit mask
constexpr int32_t kNoSeed1 = 127;     // pass-1 "no other class in this row"
constexpr int32_t kMaxFusedNx = 126;  // distances along x stay below kNoSeed1

struct FusedLayout {
  int slab_width = 0;  // W: x positions per block
  int slabs = 0;       // blocks per world
  size_t pass1_bytes = 0, pass2_bytes = 0, workspace_bytes = 0;
  size_t total() const { return pass1_bytes + pass2_bytes + workspace_bytes; }
};

size_t align16(size_t n) { return (n + 15) / 16 * 16; }

FusedLayout fused_layout(GridShape s, size_t smem_limit) {
  FusedLayout best;
  const int max_len = std::max(s.ny, s.nz);
  for (int w = std::min(s.nx, 64); w >= 1; --w) {
    FusedLayout l;
    l.slab_width = w;
    l.slabs = (s.nx + w - 1) / w;
    // equal slabs: spread the remainder instead of one thin last slab
    l.slab_width = (s.nx + l.slabs - 1) / l.slabs;
    const size_t plane = size_t(s.ny) * s.nz * size_t(l.slab_width);
    l.pass1_bytes = align16(plane);
    l.pass2_bytes = align16(plane * 2);
    l.workspace_bytes = size_t(max_len) * kThreads * 4;
    if (l.total() <= smem_limit) return l;
  }
  return best;  // slab_width 0: does not fit
}

// Bits of a 32-bit word strictly below / above position k of that word (k may lie outside it).
__device__ __forceinline__ uint32_t bits_below(int k) {
  return k <= 0 ? 0u : (k >= 32 ? ~0u : (1u << k) - 1u);
}
__device__ __forceinline__ uint32_t bits_above(int k) {
  return k < 0 ? ~0u : (k >= 31 ? 0u : ~((2u << k) - 1u));
}

__global__ void __launch_bounds__(kThreads, 1)
    fused_signed_edt_kernel(const uint8_t* __restrict__ occupancy, float* __restrict__ esdf,
                            GridShape s, int slab_width, int slabs, FusedLayout layout,
                            float resolution_m, float cap_m) {
  extern __shared__ __align__(16) unsigned char smem[];
  uint8_t* pass1 = smem;
  uint16_t* pass2 = reinterpret_cast<uint16_t*>(smem + layout.pass1_bytes);
  uint32_t* stack = reinterpret_cast<uint32_t*>(smem + layout.pass1_bytes + layout.pass2_bytes);

  const int64_t env = blockIdx.x / slabs;
  const int x0 = int(blockIdx.x % slabs) * slab_width;
  const int W = slab_width;
  const int w = min(W, s.nx - x0);  // this slab's width
  const int32_t no_seed = s.no_seed_squared();
  const uint8_t* occ = occupancy + env * s.voxels();
  const int lane = threadIdx.x & 31, warp = threadIdx.x >> 5;
  const int rows = s.ny * s.nz;

  // pass 1, along x: a warp per row; the row's occupancy as a bit mask from coalesced loads
  for (int row = warp; row < rows; row += kThreads / 32) {
    const uint8_t* r = occ + int64_t(row) * s.nx;
    uint32_t occ_bits[kMaxRowWords], valid[kMaxRowWords];
#pragma unroll
    for (int c = 0; c < kMaxRowWords; ++c) {
      const int x = c * 32 + lane;
      occ_bits[c] = __ballot_sync(0xFFFFFFFFu, x < s.nx && r[x] != 0);
      valid[c] = bits_below(s.nx - c * 32);
    }
    for (int xi = lane; xi < w; xi += 32) {
      const int x = x0 + xi;
      // the byte itself (an L1 hit): indexing occ_bits at run time would put it in local memory
      const bool o = r[x] != 0;
      int left = -1, right = -1;
#pragma unroll
      for (int c = 0; c < kMaxRowWords; ++c) {
        const uint32_t other = (o ? ~occ_bits[c] : occ_bits[c]) & valid[c];
        const uint32_t below = other & bits_below(x - c * 32);
        if (below) left = c * 32 + 31 - __clz(below);
      }
#pragma unroll
      for (int c = kMaxRowWords - 1; c >= 0; --c) {
        const uint32_t other = (o ? ~occ_bits[c] : occ_bits[c]) & valid[c];
        const uint32_t above = other & bits_above(x - c * 32);
        if (above) right = c * 32 + __ffs(above) - 1;
      }
      int d = kNoSeed1;
      if (left >= 0) d = x - left;
      if (right >= 0 && right - x < d) d = right - x;
      pass1[row * W + xi] = uint8_t((o ? 0x80 : 0) | d);
    }
  }
  __syncthreads();

  uint32_t* my_stack = stack + threadIdx.x;
  // pass 2, along y: a thread per (z, x) line; stride W between y positions
  for (int line = threadIdx.x; line < s.nz * w; line += kThreads) {
    const int z = line / w, xi = line - z * w;
    const int base = z * s.ny * W + xi;
    edt_envelope_pass_by_runs(
        s.ny, no_seed, [&](int32_t p) { return bool(pass1[base + p * W] & 0x80); },
        [&](int32_t p) {
          const int32_t g = pass1[base + p * W] & 0x7F;
          return g == kNoSeed1 ? no_seed : g * g;
        },
        my_stack, kThreads, [&](int32_t u, bool, int32_t v) { pass2[base + u * W] = uint16_t(v); });
  }
  __syncthreads();

  // pass 3, along z: a thread per (y, x) line, straight to device memory in signed metres
  float* out = esdf + env * s.voxels();
  const int plane = s.ny * W;
  for (int line = threadIdx.x; line < s.ny * w; line += kThreads) {
    const int y = line / w, xi = line - y * w;
    const int base = y * W + xi;
    const int64_t out_base = int64_t(y) * s.nx + x0 + xi;
    const int64_t out_stride = int64_t(s.ny) * s.nx;
    edt_envelope_pass_by_runs(
        s.nz, no_seed, [&](int32_t p) { return bool(pass1[base + p * plane] & 0x80); },
        [&](int32_t p) { return int32_t(pass2[base + p * plane]); }, my_stack, kThreads,
        [&](int32_t u, bool occupied, int32_t v) {
          out[out_base + u * out_stride] =
              signed_distance_m(v, occupied, no_seed, resolution_m, cap_m);
        });
  }
}

size_t smem_limit() { return size_t(device_info().max_shared_per_block_optin); }

}  // namespace

namespace detail {
bool fused_slab_edt_supported(GridShape s) {
  if (!device_info().present) return false;
  if (s.nx > kMaxFusedNx || s.no_seed_squared() > 65535) return false;
  return fused_layout(s, smem_limit()).slab_width > 0;
}

void signed_edt_fused_slab_cuda(const uint8_t* occupancy, float* esdf, int64_t n_envs,
                                GridShape shape, float resolution_m) {
  const FusedLayout layout = fused_layout(shape, smem_limit());
  const int64_t blocks = n_envs * layout.slabs;
  if (layout.slab_width <= 0 || blocks > int64_t(INT32_MAX))
    throw std::invalid_argument("signed_edt_fused_slab_cuda: grid or batch outside the kernel");
  AEROBATCH_CUDA_CHECK(cudaFuncSetAttribute(
      fused_signed_edt_kernel, cudaFuncAttributeMaxDynamicSharedMemorySize, int(layout.total())));
  fused_signed_edt_kernel<<<unsigned(blocks), kThreads, layout.total()>>>(
      occupancy, esdf, shape, layout.slab_width, layout.slabs, layout, resolution_m,
      esdf_cap_m(shape, resolution_m));
  AEROBATCH_CUDA_CHECK_LAUNCH();
}

}  // namespace detail
}  // namespace aerobatch
