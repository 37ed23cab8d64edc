// The order the refilling lanes take a batch's edges in where EdgeCheckParams::lane_sort_chunk is
// set: the batch cut into chunks of that many edges, each sorted on its own by world, then by the
// column of the grid (kChunkColumnVoxels voxels along x and y, the grid's height along z) that
// holds the edge's first endpoint. One block sorts a chunk in shared memory: a pass over the
// batch's first endpoints and envs, and 4 bytes an edge written, where a sort of the whole batch
// (planners/edge_region_order.h) copies every edge after counting them all. A block of lanes
// that walks its own share of this order reads a few columns of one world at a time, which its
// SM's L1 holds (bench/RESULTS.md, session 30). Internal to planners/ (and bench_plan and the
// tests, which time and check it).
#pragma once

#include <cstdint>

#include "host/buffer.h"
#include "kernels/esdf/grid.h"
#include "planners/edge_check.h"

namespace aerobatch::detail {

constexpr int32_t kChunkColumnVoxels = 8;

// The chunk sizes lane_sort_chunk allows (a block of 256 threads, 8, 16 or 32 edges a thread)
constexpr bool is_lane_sort_chunk(int32_t chunk) {
  return chunk == 2048 || chunk == 4096 || chunk == 8192;
}

// order[k], k in [0, edges.count): the edge taken k-th. Each chunk [c, c + chunk) of positions
// holds the edges [c, c + chunk) of the batch, by key (planners/edge_region_key.h: world, then
// column; edges whose env is out of range last), in no fixed order within a key (no result
// depends on it). On the CUDA device; asynchronous on the default stream. Throws InputError
// ("lane_sort_chunk", ...) for a chunk size is_lane_sort_chunk refuses or a batch of 2^31 edges or
// more.
Buffer<int32_t> order_edges_in_chunks_cuda(const EsdfBatchView& worlds, const EdgeBatchView& edges,
                                           int32_t chunk);

}  // namespace aerobatch::detail
