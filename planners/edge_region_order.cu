#include "planners/edge_region_order.h"

#include <cuda_runtime.h>
#include <thrust/execution_policy.h>
#include <thrust/scan.h>

#include <climits>
#include <string>

#include "host/cuda_check.h"
#include "host/error.h"
#include "planners/edge_region_key.h"

namespace aerobatch::detail {

namespace {

constexpr int kThreads = 256;

__global__ void count_regions_kernel(EdgeBatchView e, EdgeRegionKey key, uint32_t* counts) {
  const int64_t i = int64_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i < e.count) atomicAdd(&counts[uint32_t(key(e, i))], 1u);
}

__global__ void place_edges_kernel(EdgeBatchView e, EdgeRegionKey key, uint32_t* next, Vec3* a,
                                   Vec3* b, int32_t* env, int32_t* index) {
  const int64_t i = int64_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i >= e.count) return;
  const uint32_t k = atomicAdd(&next[uint32_t(key(e, i))], 1u);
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
  const EdgeRegionKey key = edge_region_key(worlds, region_voxels, region_voxels);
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
