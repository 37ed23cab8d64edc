#include "planners/edge_region_order.h"

#include <cuda_runtime.h>
#include <thrust/execution_policy.h>
#include <thrust/scan.h>

#include <string>

#include "host/cuda_check.h"
#include "host/error.h"

namespace aerobatch::detail {

namespace {

constexpr int kThreads = 256;

struct RegionKey {
  Vec3 origin_m;
  float inv_resolution;
  int32_t nx, ny, region_voxels, rx, ry;
  int64_t n_envs, regions;  // regions of the whole batch; key `regions` holds the bad envs

  // the voxel nearest p along one axis, clamped to the grid (NaN: the first)
  __device__ int32_t voxel(float p, float origin, int32_t n) const {
    float f = (p - origin) * inv_resolution + 0.5f;
    if (!(f >= 0.0f)) f = 0.0f;
    const float top = float(n - 1);
    if (f > top) f = top;
    return int32_t(f);
  }
  __device__ uint32_t operator()(const EdgeBatchView& e, int64_t i) const {
    const int32_t env = e.env[i];
    if (env < 0 || int64_t(env) >= n_envs) return uint32_t(regions);
    const Vec3 a = e.a[i];
    const int32_t x = voxel(a.x, origin_m.x, nx) / region_voxels;
    const int32_t y = voxel(a.y, origin_m.y, ny) / region_voxels;
    return uint32_t((int64_t(env) * ry + y) * rx + x);
  }
};

__global__ void count_regions_kernel(EdgeBatchView e, RegionKey key, uint32_t* counts) {
  const int64_t i = int64_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i < e.count) atomicAdd(&counts[key(e, i)], 1u);
}

__global__ void place_edges_kernel(EdgeBatchView e, RegionKey key, uint32_t* next, int32_t* order) {
  const int64_t i = int64_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i < e.count) order[atomicAdd(&next[key(e, i)], 1u)] = int32_t(i);
}

}  // namespace

Buffer<int32_t> edge_region_order_cuda(const EsdfBatchView& worlds, const EdgeBatchView& edges,
                                       int32_t region_voxels) {
  RegionKey key;
  key.origin_m = worlds.origin_m;
  key.inv_resolution = 1.0f / worlds.resolution_m;
  key.nx = worlds.shape.nx;
  key.ny = worlds.shape.ny;
  key.region_voxels = region_voxels;
  key.rx = (worlds.shape.nx + region_voxels - 1) / region_voxels;
  key.ry = (worlds.shape.ny + region_voxels - 1) / region_voxels;
  key.n_envs = worlds.n_envs;
  key.regions = int64_t(key.rx) * key.ry * worlds.n_envs;
  if (key.regions > (int64_t(1) << 26))
    throw InputError("lane_region_voxels", std::to_string(region_voxels),
                     "regions of at most 2^26 in all (" + std::to_string(key.regions) +
                         " for this batch: larger regions)");
  const int64_t n = edges.count;
  Buffer<uint32_t> next(Backend::kCuda, key.regions + 1);
  next.fill_bytes(0);
  Buffer<int32_t> order(Backend::kCuda, n);
  if (n == 0) return order;
  const int64_t blocks = (n + kThreads - 1) / kThreads;
  count_regions_kernel<<<unsigned(blocks), kThreads>>>(edges, key, next.data());
  AEROBATCH_CUDA_CHECK_LAUNCH();
  // each region's first position: the counts of the regions before it (n < 2^31: no overflow)
  thrust::exclusive_scan(thrust::device, next.data(), next.data() + key.regions + 1, next.data());
  place_edges_kernel<<<unsigned(blocks), kThreads>>>(edges, key, next.data(), order.data());
  AEROBATCH_CUDA_CHECK_LAUNCH();
  return order;
}

}  // namespace aerobatch::detail
