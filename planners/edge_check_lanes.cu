// The batched edge checker on CUDA with lanes that refill: each lane of a warp holds one edge's
// trace (EdgeTrace, planners/edge_trace.h), advances it a few steps a round, and takes the next
// unchecked edge from a global counter as soon as its own ends. One thread per edge makes a warp
// wait for its longest trace: on dense forests the longest of 32 edges takes 6.6x the mean's
// samples (bench_plan), near-tangent edges crawling at slack just above the threshold. Here a warp
// pays about the mean, plus a round's overhead (a ballot, sometimes an atomic, the trace's
// prologue) every `steps` steps. A resumed trace takes the same samples at the same points as one
// run straight through, so every result is the one-thread-per-edge kernel's bit for bit, whichever
// lane took which edge in which order (tests/test_plan_edges.cpp on the cuda backend).
#include <cuda_runtime.h>

#include "host/buffer.h"
#include "host/cuda_check.h"
#include "host/device_info.h"
#include "host/parallel_for.h"
#include "planners/edge_check_body.h"
#include "planners/edge_region_order.h"

namespace aerobatch::detail {

namespace {

constexpr int kThreads = 256;

// kPlainMemo: EdgeBody::advance_memo's field only, compiled for kMinBlocks blocks an SM (0: no
// minimum; every field in one body takes 64 registers, as the memo's alone at 4 blocks does),
// on fields of the worlds' GridForm (with_grid_form: no branch a sample)
template <bool kPlainMemo, int kMinBlocks, class Form = AnyGrid>
__global__ void __launch_bounds__(kThreads, kMinBlocks)
    edge_lanes_kernel(EdgeBody body, int64_t n, unsigned long long* next, int32_t steps,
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
  int64_t i = -1;  // the lane's edge; -1: wants one; >= n: none left
  EdgeTrace e;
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
      if constexpr (kPlainMemo)
        body.template advance_memo<Form>(e, i, steps, memo);
      else
        body.advance(e, i, steps, memo);
      if (e.done) {
        body.store(i, e.result);
        i = -1;
      }
    }
  }
}

}  // namespace

void check_edges_lanes_cuda(const EdgeBody& body, int64_t n, int32_t steps, int blocks_per_sm,
                            int resident_blocks, bool partitioned, int32_t region_voxels) {
  if (n <= 0) return;
  if (region_voxels > 0) {
    // the lanes on a copy of the batch in region order, each block on its own share of it, their
    // results then put back in the batch's order
    const RegionOrderedEdges sorted =
        order_edges_by_region_cuda(body.worlds, body.edges, region_voxels);
    const bool bound_samples = body.out.bound_samples != nullptr;
    Buffer<uint8_t> free(Backend::kCuda, n);
    Buffer<float> length(Backend::kCuda, n);
    Buffer<int32_t> samples(Backend::kCuda, n), strides(Backend::kCuda, bound_samples ? n : 0);
    EdgeBody in_order = body;
    in_order.edges = sorted.view();
    in_order.out = EdgeResultView{free.data(), length.data(), samples.data(),
                                  bound_samples ? strides.data() : nullptr};
    check_edges_lanes_cuda(in_order, n, steps, blocks_per_sm, resident_blocks, true, 0);
    scatter_edge_results_cuda(sorted.index, in_order.out, body.out);
    AEROBATCH_CUDA_CHECK(cudaDeviceSynchronize());  // the copies are freed on return
    return;
  }
  // resident warps take edges until none are left; more blocks than fit only start late
  const int64_t blocks_needed = (n + kThreads - 1) / kThreads;
  int64_t limit = cuda_grid_size_limit();
  // fewer warps than fit: each lane keeps taking edges
  if (resident_blocks > 0) limit = int64_t(device_info().multiprocessors) * resident_blocks;
  const int blocks = int(blocks_needed < limit ? blocks_needed : limit);
  Buffer<unsigned long long> next(Backend::kCuda, partitioned ? blocks : 1);
  next.fill_bytes(0);
  unsigned long long* counter = next.data();
  const auto memo_kernel = [&](auto form) {
    using Form = decltype(form);
    if (blocks_per_sm == 5)
      edge_lanes_kernel<true, 5, Form><<<blocks, kThreads>>>(body, n, counter, steps, partitioned);
    else if (blocks_per_sm == 6)
      edge_lanes_kernel<true, 6, Form><<<blocks, kThreads>>>(body, n, counter, steps, partitioned);
    else if (blocks_per_sm == 8)
      edge_lanes_kernel<true, 8, Form><<<blocks, kThreads>>>(body, n, counter, steps, partitioned);
    else
      edge_lanes_kernel<true, 4, Form><<<blocks, kThreads>>>(body, n, counter, steps, partitioned);
  };
  if (!body.plain_memo())
    edge_lanes_kernel<false, 0><<<blocks, kThreads>>>(body, n, counter, steps, partitioned);
  else
    with_grid_form(body.worlds, memo_kernel);
  AEROBATCH_CUDA_CHECK_LAUNCH();
  AEROBATCH_CUDA_CHECK(cudaDeviceSynchronize());  // `next` is freed on return
}

}  // namespace aerobatch::detail
