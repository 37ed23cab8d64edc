// The refilling-lanes loop of the CUDA edge checker (planners/edge_check_lanes.cu), generic over
// the per-edge work, so that every field the checker traces (the exact field's forms, the texture
// atlas's: planners/edge_check_texture.cu) runs the same loop. Each lane of a warp holds one
// edge's trace (EdgeTrace, planners/edge_trace.h), advances it a few steps a round, and takes the
// next unchecked edge from a global counter as soon as its own ends. A resumed trace takes the same
// samples at the same points as one run straight through, so every result is the one-thread-per-
// edge kernel's bit for bit, whichever lane took which edge in which order.
//
// Body: `Trace begin(int64_t) const`, `void advance(Trace&, int64_t, int32_t steps, CellMemo&)
// const`, `void store(int64_t, const EdgeCheckResult&) const`, and members `worlds`, `edges`,
// `out` (EsdfBatchView, EdgeBatchView, EdgeResultView) for the region order; Trace has `done`
// and `result` (EdgeTrace of planners/edge_trace.h, EdgeProbeTrace of planners/edge_probe.h).
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

#include "host/buffer.h"
#include "host/cuda_check.h"
#include "host/device_info.h"
#include "host/parallel_for.h"
#include "planners/edge_region_order.h"
#include "planners/edge_trace.h"

namespace aerobatch::detail {

constexpr int kEdgeLaneThreads = 256;

// kMinBlocks: the blocks an SM the kernel is compiled for (0: no minimum)
template <class Body, int kMinBlocks>
__global__ void __launch_bounds__(kEdgeLaneThreads, kMinBlocks)
    edge_lanes_kernel(Body body, int64_t n, unsigned long long* next, int32_t steps,
                      bool partitioned) {
  const unsigned lane = threadIdx.x & 31u;
  // partitioned: the block takes the edges of its own contiguous share [lo, n) through its own
  // counter, so that an SM's lanes hold edges that neighbour in the batch (and share its L1)
  int64_t lo = 0;
  if (partitioned) {
    const int64_t total = n, blocks = int64_t(gridDim.x), b = int64_t(blockIdx.x);
    lo = total * b / blocks;
    n = total * (b + 1) / blocks;
    next += b;
  }
  int64_t i = -1;             // the lane's edge; -1: wants one; >= n: none left
  decltype(body.begin(0)) e;  // the body's trace state (EdgeTrace, EdgeProbeTrace)
  CellMemo memo;  // the lane's, across rounds and edges: a round's first sample often hits it
  for (;;) {
    const unsigned want = __ballot_sync(0xFFFFFFFFu, i < 0);
    if (want) {  // one atomic per warp for all its lanes that want an edge
      const int leader = __ffs(int(want)) - 1;
      unsigned long long base = 0;
      if (int(lane) == leader) base = atomicAdd(next, (unsigned long long)__popc(int(want)));
      base = __shfl_sync(0xFFFFFFFFu, base, leader);
      if (i < 0) {
        i = lo + int64_t(base) + __popc(int(want & ((1u << lane) - 1u)));
        if (i < n) e = body.begin(i);
      }
    }
    const bool busy = i < n;
    if (!__any_sync(0xFFFFFFFFu, busy)) return;
    if (busy) {
      body.advance(e, i, steps, memo);
      if (e.done) {
        body.store(i, e.result);
        i = -1;
      }
    }
  }
}

// Body on a reordered copy of the batch: edge k of the copy is edge index[k] of the batch, and its
// result goes there
template <class Body>
struct ThroughIndex : Body {
  const int32_t* index;
  ThroughIndex(const Body& b, const int32_t* i) : Body(b), index(i) {}
  __device__ void store(int64_t k, const EdgeCheckResult& r) const { Body::store(index[k], r); }
};

// How a launch of the lanes is shaped (EdgeCheckParams' lane_* fields)
struct EdgeLaneLaunch {
  int32_t steps = 2;
  int resident_blocks = 0;  // blocks an SM; 0: as many as the grid limit allows
  bool partitioned = false;
  int32_t region_voxels = 0;  // > 0: on a copy of the batch in region order (then partitioned)
};

// The launch params' lane_* fields ask for
inline EdgeLaneLaunch edge_lane_launch(const EdgeCheckParams& p) {
  return {p.lane_steps, p.lane_resident_blocks, p.lane_partition, p.lane_region_voxels};
}

// body over edges [0, n) with edge_lanes_kernel<Body, kMinBlocks> in the batch's order;
// synchronises before it returns
template <int kMinBlocks, class Body>
void launch_edge_lanes(const Body& body, int64_t n, const EdgeLaneLaunch& l) {
  // resident warps take edges until none are left; more blocks than fit only start late
  const int64_t blocks_needed = (n + kEdgeLaneThreads - 1) / kEdgeLaneThreads;
  int64_t limit = cuda_grid_size_limit();
  int per_sm = l.resident_blocks;
  // shares: a share a resident block, as the occupancy API counts them. Blocks beyond those only
  // start when others end, and their shares, small then, would be checked far from their
  // neighbours' (bench/RESULTS.md, session 28)
  if (l.partitioned && per_sm == 0) {
    AEROBATCH_CUDA_CHECK(cudaOccupancyMaxActiveBlocksPerMultiprocessor(
        &per_sm, edge_lanes_kernel<Body, kMinBlocks>, kEdgeLaneThreads, 0));
    if (per_sm < 1) per_sm = 1;
  }
  // fewer warps than fit: each lane keeps taking edges
  if (per_sm > 0) limit = int64_t(device_info().multiprocessors) * per_sm;
  const int blocks = int(blocks_needed < limit ? blocks_needed : limit);
  Buffer<unsigned long long> next(Backend::kCuda, l.partitioned ? blocks : 1);
  next.fill_bytes(0);
  edge_lanes_kernel<Body, kMinBlocks>
      <<<blocks, kEdgeLaneThreads>>>(body, n, next.data(), l.steps, l.partitioned);
  AEROBATCH_CUDA_CHECK_LAUNCH();
  AEROBATCH_CUDA_CHECK(cudaDeviceSynchronize());  // `next` is freed on return
}

// launch_edge_lanes, or where l.region_voxels > 0 the lanes on a copy of the batch in region
// order, each block on its own share of it, each result stored straight to its edge's place in
// the batch's order
template <int kMinBlocks, class Body>
void run_edge_lanes(const Body& body, int64_t n, const EdgeLaneLaunch& l) {
  if (n <= 0) return;
  if (l.region_voxels <= 0) {
    launch_edge_lanes<kMinBlocks>(body, n, l);
    return;
  }
  const RegionOrderedEdges sorted =
      order_edges_by_region_cuda(body.worlds, body.edges, l.region_voxels);
  ThroughIndex<Body> in_order{body, sorted.index.data()};
  in_order.edges = sorted.view();
  EdgeLaneLaunch shares = l;
  shares.partitioned = true;
  launch_edge_lanes<kMinBlocks>(in_order, n, shares);  // synchronises: the copy is freed after
}

}  // namespace aerobatch::detail
