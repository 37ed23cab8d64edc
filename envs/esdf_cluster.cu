// The fused CUDA signed EDT, cluster form (EdtMethod::kFusedCluster, the CUDA default where the
// grid fits; bitwise equal to the portable passes on a GPU run): one thread-block cluster per
// world. Each block of the cluster owns a few z-planes in shared memory; passes 1 (x) and 2 (y)
// stay inside a plane, and pass 3 (z) reads the other blocks' planes through distributed shared
// memory. Device memory sees the occupancy read once and the float ESDF written once: the
// single-pass memory floor.
//
// Why not Meijster's envelope here (as the portable passes use): a line's envelope is a serial
// chain of dependent shared-memory operations, and a block of threads that each own a line hides
// none of that latency (the first version of this kernel ran at 72x the memory floor). Here every
// voxel is its own thread of work: the exact minimum over the line, f(p) + (u - p)^2, searched
// outward from u and stopped once (u - p)^2 alone reaches the best value found. The result is the
// same integer as the envelope's, so the floats are bit-identical to the portable passes
// (tests/test_gpu_equivalence.cpp). The cost grows with the distances: an empty world scans
// whole lines.
//
// Shared memory per block, uint16 per voxel, bit 15 = occupied, bits 0-14 = the squared distance
// (voxels^2) to the nearest voxel of the other class so far, clamped to no_seed:
//   line1  [plane][y][x]: after pass 1 (along x)
//   plane2 [plane][y][x]: after pass 2 (along y); read by the whole cluster in pass 3
#include <cooperative_groups.h>
#include <cuda_runtime.h>

#include <algorithm>

#include "envs/esdf.h"
#include "host/cuda_check.h"
#include "host/device_info.h"
#include "kernels/esdf/edt_line.h"

namespace aerobatch {

namespace {

namespace cg = cooperative_groups;

constexpr int kThreads = 384;
constexpr int kMaxCluster = 8;   // the portable cluster size limit
constexpr int kMaxRowWords = 4;  // rows of up to 128 voxels as a 128-bit mask
constexpr uint16_t kOccupiedBit = 0x8000;
constexpr int32_t kMaxNoSeed = 0x7FFF;

struct ClusterLayout {
  int cluster = 0;  // blocks per world
  int planes_per_block = 0;
  size_t bytes = 0;  // dynamic shared memory per block
};

ClusterLayout cluster_layout(GridShape s, size_t smem_limit) {
  ClusterLayout l;
  if (s.nx > 32 * kMaxRowWords || s.no_seed_squared() > kMaxNoSeed) return l;
  const int ppb = (s.nz + kMaxCluster - 1) / kMaxCluster;
  const size_t bytes = size_t(2) * ppb * size_t(s.nx) * s.ny * sizeof(uint16_t);
  if (bytes > smem_limit) return l;
  l.planes_per_block = ppb;
  l.cluster = (s.nz + ppb - 1) / ppb;  // no block without a plane
  l.bytes = bytes;
  return l;
}

// Bits of a 32-bit word strictly below / above position k of that word (k may lie outside it).
__device__ __forceinline__ uint32_t bits_below(int k) {
  return k <= 0 ? 0u : (k >= 32 ? ~0u : (1u << k) - 1u);
}
__device__ __forceinline__ uint32_t bits_above(int k) {
  return k < 0 ? ~0u : (k >= 31 ? 0u : ~((2u << k) - 1u));
}

// The value voxel entry `e` contributes to the field of class `cls`: other-class voxels are seeds.
__device__ __forceinline__ int32_t field_value(uint16_t e, uint16_t cls) {
  return (e & kOccupiedBit) == cls ? int32_t(e & kMaxNoSeed) : 0;
}

__global__ void __launch_bounds__(kThreads)
    cluster_signed_edt_kernel(const uint8_t* __restrict__ occupancy, float* __restrict__ esdf,
                              GridShape s, int planes_per_block, float resolution_m, float cap_m) {
  extern __shared__ __align__(16) uint16_t smem[];
  cg::cluster_group cluster = cg::this_cluster();
  const int rank = int(cluster.block_rank());
  const int64_t env = blockIdx.x / cluster.num_blocks();
  const int plane = s.nx * s.ny;
  const int z0 = rank * planes_per_block;
  const int planes = max(0, min(planes_per_block, s.nz - z0));
  uint16_t* line1 = smem;
  uint16_t* plane2 = smem + planes_per_block * plane;
  const int32_t no_seed = s.no_seed_squared();
  const uint8_t* occ = occupancy + env * s.voxels() + int64_t(z0) * plane;
  const int lane = threadIdx.x & 31, warp = threadIdx.x >> 5;

  // pass 1, along x: a warp per row, the row's occupancy as a 128-bit mask from coalesced loads
  for (int row = warp; row < planes * s.ny; row += kThreads / 32) {
    const uint8_t* r = occ + int64_t(row) * s.nx;
    uint32_t bits[kMaxRowWords];
    bool mine[kMaxRowWords];
#pragma unroll
    for (int c = 0; c < kMaxRowWords; ++c) {
      const int x = c * 32 + lane;
      mine[c] = x < s.nx && r[x] != 0;
      bits[c] = __ballot_sync(0xFFFFFFFFu, mine[c]);
    }
#pragma unroll
    for (int c = 0; c < kMaxRowWords; ++c) {
      const int x = c * 32 + lane;
      if (x >= s.nx) continue;
      int left = -1, right = -1;
#pragma unroll
      for (int w = 0; w < kMaxRowWords; ++w) {
        const uint32_t other = (mine[c] ? ~bits[w] : bits[w]) & bits_below(s.nx - w * 32);
        const uint32_t below = other & bits_below(x - w * 32);
        if (below) left = w * 32 + 31 - __clz(below);
      }
#pragma unroll
      for (int w = kMaxRowWords - 1; w >= 0; --w) {
        const uint32_t other = (mine[c] ? ~bits[w] : bits[w]) & bits_below(s.nx - w * 32);
        const uint32_t above = other & bits_above(x - w * 32);
        if (above) right = w * 32 + __ffs(above) - 1;
      }
      int32_t d2 = no_seed;
      if (left >= 0) d2 = (x - left) * (x - left);
      if (right >= 0 && (right - x) * (right - x) < d2) d2 = (right - x) * (right - x);
      line1[row * s.nx + x] = uint16_t((mine[c] ? kOccupiedBit : 0) | d2);
    }
  }
  __syncthreads();

  // pass 2, along y: each voxel searches its y-line outward from itself
  for (int v = threadIdx.x; v < planes * plane; v += kThreads) {
    const int pz = v / plane, in_plane = v - pz * plane;
    const int y = in_plane / s.nx, x = in_plane - y * s.nx;
    const uint16_t* column = line1 + pz * plane + x;
    const uint16_t own = column[y * s.nx];
    const uint16_t cls = own & kOccupiedBit;
    int32_t best = own & kMaxNoSeed;
    for (int k = 1; k * k < best; ++k) {
      const bool lo = y - k >= 0, hi = y + k < s.ny;
      if (!lo && !hi) break;
      if (lo) best = min(best, field_value(column[(y - k) * s.nx], cls) + k * k);
      if (hi) best = min(best, field_value(column[(y + k) * s.nx], cls) + k * k);
    }
    plane2[v] = uint16_t(cls | best);
  }
  cluster.sync();  // every block's plane2 is complete and visible to the cluster

  // pass 3, along z: each voxel searches its z-line across the cluster's planes
  float* out = esdf + env * s.voxels();
  for (int v = threadIdx.x; v < planes * plane; v += kThreads) {
    const int pz = v / plane, in_plane = v - pz * plane;
    const int z = z0 + pz;
    const uint16_t own = plane2[v];
    const uint16_t cls = own & kOccupiedBit;
    int32_t best = own & kMaxNoSeed;
    for (int k = 1; k * k < best; ++k) {
      const bool lo = z - k >= 0, hi = z + k < s.nz;
      if (!lo && !hi) break;
      if (lo) {
        const int zz = z - k, owner = zz / planes_per_block;
        const uint16_t* remote = cluster.map_shared_rank(plane2, owner);
        best =
            min(best, field_value(remote[(zz - owner * planes_per_block) * plane + in_plane], cls) +
                          k * k);
      }
      if (hi) {
        const int zz = z + k, owner = zz / planes_per_block;
        const uint16_t* remote = cluster.map_shared_rank(plane2, owner);
        best =
            min(best, field_value(remote[(zz - owner * planes_per_block) * plane + in_plane], cls) +
                          k * k);
      }
    }
    out[int64_t(z) * plane + in_plane] =
        signed_distance_m(best, cls != 0, no_seed, resolution_m, cap_m);
  }
  cluster.sync();  // keep this block's shared memory alive until the cluster has read it
}

size_t smem_limit() { return size_t(device_info().max_shared_per_block_optin); }

}  // namespace

bool fused_cluster_edt_supported(GridShape s) {
  if (!device_info().present || device_info().compute_major < 9) return false;  // clusters: sm_90+
  return cluster_layout(s, smem_limit()).cluster > 0;
}

namespace detail {

void signed_edt_fused_cluster_cuda(const uint8_t* occupancy, float* esdf, int64_t n_envs,
                                   GridShape shape, float resolution_m) {
  const ClusterLayout layout = cluster_layout(shape, smem_limit());
  const int64_t blocks = n_envs * layout.cluster;
  if (layout.cluster <= 0 || blocks > int64_t(INT32_MAX))
    throw std::invalid_argument(
        "signed_edt_fused_cluster_cuda: grid or batch outside the fused kernel");
  AEROBATCH_CUDA_CHECK(cudaFuncSetAttribute(
      cluster_signed_edt_kernel, cudaFuncAttributeMaxDynamicSharedMemorySize, int(layout.bytes)));
  cudaLaunchConfig_t config = {};
  config.gridDim = dim3(unsigned(blocks));
  config.blockDim = dim3(kThreads);
  config.dynamicSmemBytes = layout.bytes;
  cudaLaunchAttribute attribute[1];
  attribute[0].id = cudaLaunchAttributeClusterDimension;
  attribute[0].val.clusterDim.x = unsigned(layout.cluster);
  attribute[0].val.clusterDim.y = 1;
  attribute[0].val.clusterDim.z = 1;
  config.attrs = attribute;
  config.numAttrs = 1;
  AEROBATCH_CUDA_CHECK(cudaLaunchKernelEx(&config, cluster_signed_edt_kernel, occupancy, esdf,
                                          shape, layout.planes_per_block, resolution_m,
                                          esdf_cap_m(shape, resolution_m)));
  AEROBATCH_CUDA_CHECK_LAUNCH();
}

}  // namespace detail
}  // namespace aerobatch
