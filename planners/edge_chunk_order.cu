#include "planners/edge_chunk_order.h"

#include <cuda_runtime.h>

#include <climits>
#include <cub/block/block_radix_sort.cuh>
#include <cub/block/block_reduce.cuh>
#include <string>

#include "host/cuda_check.h"
#include "host/error.h"
#include "planners/edge_region_key.h"

namespace aerobatch::detail {

namespace {

constexpr int kThreads = 256;

// One block a chunk of kThreads * kItems edges: each key less the chunk's least, so that the radix
// passes cover only the bits the chunk's keys span (a few worlds' columns: 8 to 10 bits for a
// batch grouped by world)
template <int kItems>
__global__ void __launch_bounds__(kThreads)
    chunk_order_kernel(EdgeBatchView e, EdgeRegionKey key, int32_t* order) {
  using Sort = cub::BlockRadixSort<uint32_t, kThreads, kItems, int32_t>;
  using Reduce = cub::BlockReduce<uint32_t, kThreads>;
  __shared__ union {
    typename Sort::TempStorage sort;
    typename Reduce::TempStorage reduce;
  } shared;
  __shared__ uint32_t least, span;
  constexpr int64_t kChunk = int64_t(kThreads) * kItems;
  const int64_t first = int64_t(blockIdx.x) * kChunk;
  // striped: item j of thread t is edge first + j * kThreads + t (coalesced loads and stores)
  uint32_t k[kItems];  // keys < key.regions + 1 <= UINT32_MAX
  int32_t edge[kItems];
  uint32_t lo = UINT32_MAX, hi = 0;
  for (int j = 0; j < kItems; ++j) {
    const int64_t i = first + int64_t(j) * kThreads + threadIdx.x;
    edge[j] = i < e.count ? int32_t(i) : -1;
    k[j] = edge[j] >= 0 ? uint32_t(key(e, i)) : 0u;
    if (edge[j] >= 0) {
      lo = k[j] < lo ? k[j] : lo;
      hi = k[j] > hi ? k[j] : hi;
    }
  }
  const auto min_of = [](uint32_t x, uint32_t y) { return x < y ? x : y; };
  const auto max_of = [](uint32_t x, uint32_t y) { return x > y ? x : y; };
  const uint32_t block_lo = Reduce(shared.reduce).Reduce(lo, min_of);
  if (threadIdx.x == 0) least = block_lo;
  __syncthreads();
  const uint32_t block_hi = Reduce(shared.reduce).Reduce(hi, max_of);
  if (threadIdx.x == 0) span = block_hi - least;
  __syncthreads();
  // past the batch's end: key span + 1, after every edge's, and not stored
  for (int j = 0; j < kItems; ++j) k[j] = edge[j] >= 0 ? k[j] - least : span + 1u;
  const int end_bit = 32 - __clz(int(span + 1u));
  Sort(shared.sort).SortBlockedToStriped(k, edge, 0, end_bit);
  for (int j = 0; j < kItems; ++j) {
    const int64_t p = first + int64_t(j) * kThreads + threadIdx.x;
    if (p < e.count) order[p] = edge[j];
  }
}

}  // namespace

Buffer<int32_t> order_edges_in_chunks_cuda(const EsdfBatchView& worlds, const EdgeBatchView& edges,
                                           int32_t chunk) {
  const int64_t n = edges.count;
  if (!is_lane_sort_chunk(chunk))
    throw InputError("lane_sort_chunk", std::to_string(chunk), "0 (off), 2048, 4096 or 8192");
  if (n > int64_t(INT_MAX))
    throw InputError("lane_sort_chunk", std::to_string(chunk),
                     "0 for batches of 2^31 edges or more (" + std::to_string(n) + " here)");
  const EdgeRegionKey key =
      edge_region_key(worlds, kChunkColumnVoxels, worlds.shape.nz > 0 ? worlds.shape.nz : 1);
  if (key.regions >= int64_t(UINT32_MAX))
    throw InputError(
        "lane_sort_chunk", std::to_string(chunk),
        "0 for batches of 2^32 columns or more (" + std::to_string(key.regions) + " here)");
  Buffer<int32_t> order(Backend::kCuda, n);
  if (n == 0) return order;
  const unsigned blocks = unsigned((n + chunk - 1) / chunk);
  if (chunk == 2048)
    chunk_order_kernel<8><<<blocks, kThreads>>>(edges, key, order.data());
  else if (chunk == 4096)
    chunk_order_kernel<16><<<blocks, kThreads>>>(edges, key, order.data());
  else
    chunk_order_kernel<32><<<blocks, kThreads>>>(edges, key, order.data());
  AEROBATCH_CUDA_CHECK_LAUNCH();
  return order;
}

}  // namespace aerobatch::detail
