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
#include "host/parallel_for.h"
#include "planners/edge_check_body.h"

namespace aerobatch::detail {

namespace {

constexpr int kThreads = 256;

// The prefetch (EdgeCheckParams::lane_prefetch): how far ahead of the counter, in edges, a claim
// brings the edges' endpoints and envs into L2, and reads the env whose field it brings in at its
// warp's next claim. A warp's sample waits for its slowest lane, and with 20 lanes on as many
// lines one of them nearly always misses L2 (81.7 % hits a sector, session 24's profile): the
// misses are the endpoints, read once, and each world's field, first read when its edges start.
// 7.6e9 edges/s claim 16,384 edges in about 2 us; 65,536 is under three forest worlds' edges.
constexpr int64_t kEdgesAhead = 16384;
constexpr int64_t kWorldAhead = 65536;

// A hint that brings the whole 16-byte blocks inside [begin, end) into L2 (sm_90's bulk prefetch:
// one instruction, any length), reading nothing outside the range.
__device__ __forceinline__ void prefetch_l2(const void* begin, const void* end) {
  uintptr_t b = (reinterpret_cast<uintptr_t>(begin) + 15u) & ~uintptr_t(15);
  const uintptr_t e = reinterpret_cast<uintptr_t>(end) & ~uintptr_t(15);
  while (b < e) {
    const uintptr_t left = e - b;
    const uint32_t size = left < (uintptr_t(1) << 30) ? uint32_t(left) : (1u << 30);
    asm volatile("cp.async.bulk.prefetch.L2.global [%0], %1;" ::"l"(b), "r"(size) : "memory");
    b += size;
  }
}

// kPlainMemo: EdgeBody::advance_memo's field only, compiled for kMinBlocks blocks an SM (0: no
// minimum; every field in one body takes 64 registers, as the memo's alone at 4 blocks does),
// on fields of the worlds' GridForm (with_grid_form: no branch a sample)
// next[0]: the counter; next[1]: 1 + the highest world whose field a claim prefetched (kPrefetch)
template <bool kPlainMemo, int kMinBlocks, class Form = AnyGrid, bool kPrefetch = false>
__global__ void __launch_bounds__(kThreads, kMinBlocks)
    edge_lanes_kernel(EdgeBody body, int64_t n, unsigned long long* next, int32_t steps) {
  const unsigned lane = threadIdx.x & 31u;
  int64_t i = -1;  // the lane's edge; -1: wants one; >= n: none left
  EdgeTrace e;
  CellMemo memo;  // the lane's, across rounds and edges: a round's first sample often hits it
  int32_t ahead_env = -1;  // kPrefetch: read at the warp's last claim, prefetched at its next
  for (;;) {
    const unsigned want = __ballot_sync(0xFFFFFFFFu, i < 0);
    if (want) {  // one atomic per warp for all its lanes that want an edge
      const int leader = __ffs(int(want)) - 1;
      unsigned long long base = 0;
      if (int(lane) == leader) {
        const int64_t k = __popc(int(want));
        base = atomicAdd(next, (unsigned long long)k);
        if constexpr (kPrefetch) {
          const EdgeBatchView& E = body.edges;
          const int64_t j0 = int64_t(base) + kEdgesAhead;
          const int64_t j1 = j0 + k < n ? j0 + k : n;
          if (j0 < j1) {
            prefetch_l2(E.a + j0, E.a + j1);
            prefetch_l2(E.b + j0, E.b + j1);
            prefetch_l2(E.env + j0, E.env + j1);
          }
          // each world's field once, the first time a claim sees it ahead (worlds come in order
          // in a grouped batch; in any other order the mark soon stops all but a few)
          if (ahead_env >= 0 && ahead_env < body.worlds.n_envs &&
              atomicMax(next + 1, (unsigned long long)ahead_env + 1) <
                  (unsigned long long)ahead_env + 1) {
            const float* f = body.worlds.env(ahead_env);
            prefetch_l2(f, f + body.worlds.shape.voxels());
          }
        }
      }
      base = __shfl_sync(0xFFFFFFFFu, base, leader);
      if constexpr (kPrefetch) {
        // every lane reads the one env, so that whichever lane leads the next claim has it; read
        // now, used a claim later: no lane waits for it
        const int64_t w = int64_t(base) + kWorldAhead;
        ahead_env = w < n ? body.edges.env[w] : -1;
      }
      if (i < 0) {
        i = int64_t(base) + __popc(int(want & ((1u << lane) - 1u)));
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
                            bool prefetch) {
  if (n <= 0) return;
  Buffer<unsigned long long> next(Backend::kCuda, 2);
  next.fill_bytes(0);
  // resident warps take edges until none are left; more blocks than fit only start late
  const int64_t blocks_needed = (n + kThreads - 1) / kThreads;
  const int64_t limit = cuda_grid_size_limit();
  const int blocks = int(blocks_needed < limit ? blocks_needed : limit);
  unsigned long long* counter = next.data();
  const auto memo_kernel = [&](auto form) {
    using Form = decltype(form);
    if (blocks_per_sm == 5)
      edge_lanes_kernel<true, 5, Form><<<blocks, kThreads>>>(body, n, counter, steps);
    else if (blocks_per_sm == 6)
      edge_lanes_kernel<true, 6, Form><<<blocks, kThreads>>>(body, n, counter, steps);
    else if (blocks_per_sm == 8)
      edge_lanes_kernel<true, 8, Form><<<blocks, kThreads>>>(body, n, counter, steps);
    else if (prefetch)
      edge_lanes_kernel<true, 4, Form, true><<<blocks, kThreads>>>(body, n, counter, steps);
    else
      edge_lanes_kernel<true, 4, Form><<<blocks, kThreads>>>(body, n, counter, steps);
  };
  if (!body.plain_memo())
    edge_lanes_kernel<false, 0><<<blocks, kThreads>>>(body, n, counter, steps);
  else
    with_grid_form(body.worlds, memo_kernel);
  AEROBATCH_CUDA_CHECK_LAUNCH();
  AEROBATCH_CUDA_CHECK(cudaDeviceSynchronize());  // `next` is freed on return
}

}  // namespace aerobatch::detail
