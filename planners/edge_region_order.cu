#include "planners/edge_region_order.h"

#include <cuda_runtime.h>
#include <thrust/execution_policy.h>
#include <thrust/scan.h>

#include <climits>
#include <string>

#include "host/cuda_check.h"
#include "host/error.h"

namespace aerobatch::detail {

namespace {

constexpr int kThreads = 256;

struct RegionKey {
  Vec3 origin_m;
  float inv_resolution;
  GridShape shape;
  int32_t side, rx, ry, rz;
  int64_t n_envs, regions;  // regions of the whole batch; key `regions` holds the bad envs

  // the voxel nearest p along one axis, clamped to the grid (NaN: the first), then its region
  __device__ int32_t region(float p, float origin, int32_t n) const {
    float f = (p - origin) * inv_resolution + 0.5f;
    if (!(f >= 0.0f)) f = 0.0f;
    const float top = float(n - 1);
    if (f > top) f = top;
    return int32_t(f) / side;
  }
  __device__ uint32_t operator()(const EdgeBatchView& e, int64_t i) const {
    const int32_t env = e.env[i];
    if (env < 0 || int64_t(env) >= n_envs) return uint32_t(regions);
    const Vec3 a = e.a[i];
    const int64_t z = region(a.z, origin_m.z, shape.nz), y = region(a.y, origin_m.y, shape.ny);
    return uint32_t(((int64_t(env) * rz + z) * ry + y) * rx + region(a.x, origin_m.x, shape.nx));
  }
};

__global__ void count_regions_kernel(EdgeBatchView e, RegionKey key, uint32_t* counts) {
  const int64_t i = int64_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i < e.count) atomicAdd(&counts[key(e, i)], 1u);
}

__global__ void place_edges_kernel(EdgeBatchView e, RegionKey key, uint32_t* next, Vec3* a, Vec3* b,
                                   int32_t* env, int32_t* index) {
  const int64_t i = int64_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i >= e.count) return;
  const uint32_t k = atomicAdd(&next[key(e, i)], 1u);
  a[k] = e.a[i];
  b[k] = e.b[i];
  env[k] = e.env[i];
  index[k] = int32_t(i);
}

unsigned grid_for(int64_t n) { return unsigned((n + kThreads - 1) / kThreads); }

}  // namespace

RegionOrderedEdges order_edges_by_region_cuda(const EsdfBatchView& worlds,
                                              const EdgeBatchView& edges, int32_t region_voxels) {
  const int64_t n = edges.count;
  if (n > int64_t(INT_MAX))
    throw InputError("lane_region_voxels", std::to_string(region_voxels),
                     "0 for batches of 2^31 edges or more (" + std::to_string(n) + " here)");
  RegionKey key;
  key.origin_m = worlds.origin_m;
  key.inv_resolution = 1.0f / worlds.resolution_m;
  key.shape = worlds.shape;
  key.side = region_voxels;
  key.rx = (worlds.shape.nx + region_voxels - 1) / region_voxels;
  key.ry = (worlds.shape.ny + region_voxels - 1) / region_voxels;
  key.rz = (worlds.shape.nz + region_voxels - 1) / region_voxels;
  key.n_envs = worlds.n_envs;
  key.regions = int64_t(key.rx) * key.ry * key.rz * worlds.n_envs;
  if (key.regions > (int64_t(1) << 28))
    throw InputError("lane_region_voxels", std::to_string(region_voxels),
                     "regions of at most 2^28 in all (" + std::to_string(key.regions) +
                         " for this batch: larger regions)");
  RegionOrderedEdges r{Buffer<Vec3>(Backend::kCuda, n), Buffer<Vec3>(Backend::kCuda, n),
                       Buffer<int32_t>(Backend::kCuda, n), Buffer<int32_t>(Backend::kCuda, n)};
  if (n == 0) return r;
  Buffer<uint32_t> next(Backend::kCuda, key.regions + 1);
  next.fill_bytes(0);
  count_regions_kernel<<<grid_for(n), kThreads>>>(edges, key, next.data());
  AEROBATCH_CUDA_CHECK_LAUNCH();
  // each region's first position: the counts of the regions before it (n < 2^31: no overflow)
  thrust::exclusive_scan(thrust::device, next.data(), next.data() + key.regions + 1, next.data());
  place_edges_kernel<<<grid_for(n), kThreads>>>(edges, key, next.data(), r.a.data(), r.b.data(),
                                                r.env.data(), r.index.data());
  AEROBATCH_CUDA_CHECK_LAUNCH();
  return r;
}

}  // namespace aerobatch::detail
