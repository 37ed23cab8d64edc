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

// The prefetch (EdgeCheckParams::lane_prefetch_ahead = `ahead`). A warp's sample waits for its
// slowest lane, and with 20 lanes on as many lines one of them nearly always misses L2 (81.7 %
// hits a sector, session 24's profile): the misses are the endpoints, read once, and each world's
// field, first read when its edges start. So a claim of k edges brings into L2 the endpoints and
// envs of the k edges `ahead` past its own, and its lanes read the envs of the k edges 4 x `ahead`
// past it. At the warp's next claim, where two neighbouring lanes read different envs, the later
// one's world starts there and that lane brings its field into L2: once a world, with no atomic,
// since the claims' ranges do not overlap. Only where one world starts in a claim's range (a
// batch grouped by world; in any other order the envs change at many lanes, and nothing is
// fetched), and a world starting at a range's first edge is missed. At 7.6e9 edges/s the counter
// passes 16,384 edges in about 2 us.
constexpr int64_t kWorldAheadFactor = 4;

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
template <bool kPlainMemo, int kMinBlocks, class Form = AnyGrid, bool kPrefetch = false>
__global__ void __launch_bounds__(kThreads, kMinBlocks)
    edge_lanes_kernel(EdgeBody body, int64_t n, unsigned long long* next, int32_t steps,
                      int64_t ahead) {
  const unsigned lane = threadIdx.x & 31u;
  int64_t i = -1;  // the lane's edge; -1: wants one; >= n: none left
  EdgeTrace e;
  CellMemo memo;  // the lane's, across rounds and edges: a round's first sample often hits it
  // kPrefetch: the env this lane read 4 x ahead at the warp's last claim (-1: none), and how many
  // lanes read one then
  int32_t ahead_env = -1, ahead_lanes = 0;
  for (;;) {
    const unsigned want = __ballot_sync(0xFFFFFFFFu, i < 0);
    if (want) {  // one atomic per warp for all its lanes that want an edge
      const int leader = __ffs(int(want)) - 1;
      const int k = __popc(int(want));
      if constexpr (kPrefetch) {
        const int32_t before = __shfl_up_sync(0xFFFFFFFFu, ahead_env, 1);
        const bool starts = lane >= 1u && int(lane) < ahead_lanes && ahead_env != before &&
                            ahead_env >= 0 && ahead_env < body.worlds.n_envs;
        if (__popc(int(__ballot_sync(0xFFFFFFFFu, starts))) == 1 && starts) {
          const float* f = body.worlds.env(ahead_env);
          prefetch_l2(f, f + body.worlds.shape.voxels());
        }
      }
      unsigned long long base = 0;
      if (int(lane) == leader) {
        base = atomicAdd(next, (unsigned long long)k);
        if constexpr (kPrefetch) {
          const EdgeBatchView& E = body.edges;
          const int64_t j0 = int64_t(base) + ahead;
          const int64_t j1 = j0 + k < n ? j0 + k : n;
          if (j0 < j1) {
            prefetch_l2(E.a + j0, E.a + j1);
            prefetch_l2(E.b + j0, E.b + j1);
            prefetch_l2(E.env + j0, E.env + j1);
          }
        }
      }
      base = __shfl_sync(0xFFFFFFFFu, base, leader);
      if constexpr (kPrefetch) {
        // read now, compared at the next claim: no lane waits for it
        const int64_t w = int64_t(base) + kWorldAheadFactor * ahead + lane;
        ahead_env = int(lane) < k && w < n ? body.edges.env[w] : -1;
        ahead_lanes = k;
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
                            int64_t prefetch_ahead) {
  if (n <= 0) return;
  Buffer<unsigned long long> next(Backend::kCuda, 1);
  next.fill_bytes(0);
  // resident warps take edges until none are left; more blocks than fit only start late
  const int64_t blocks_needed = (n + kThreads - 1) / kThreads;
  const int64_t limit = cuda_grid_size_limit();
  const int blocks = int(blocks_needed < limit ? blocks_needed : limit);
  unsigned long long* counter = next.data();
  const auto memo_kernel = [&](auto form) {
    using Form = decltype(form);
    if (blocks_per_sm == 5)
      edge_lanes_kernel<true, 5, Form><<<blocks, kThreads>>>(body, n, counter, steps, 0);
    else if (blocks_per_sm == 6)
      edge_lanes_kernel<true, 6, Form><<<blocks, kThreads>>>(body, n, counter, steps, 0);
    else if (blocks_per_sm == 8)
      edge_lanes_kernel<true, 8, Form><<<blocks, kThreads>>>(body, n, counter, steps, 0);
    else if (prefetch_ahead > 0)
      edge_lanes_kernel<true, 4, Form, true>
          <<<blocks, kThreads>>>(body, n, counter, steps, prefetch_ahead);
    else
      edge_lanes_kernel<true, 4, Form><<<blocks, kThreads>>>(body, n, counter, steps, 0);
  };
  if (!body.plain_memo())
    edge_lanes_kernel<false, 0><<<blocks, kThreads>>>(body, n, counter, steps, 0);
  else
    with_grid_form(body.worlds, memo_kernel);
  AEROBATCH_CUDA_CHECK_LAUNCH();
  AEROBATCH_CUDA_CHECK(cudaDeviceSynchronize());  // `next` is freed on return
}

}  // namespace aerobatch::detail
