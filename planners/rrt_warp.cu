// The RRT family with a warp per env (RrtBody::run with a WarpTeam): the tree scans that dominate
// an iteration (nearest node, near ball, best rescan) run 32 nodes at a time, and a sweep of
// 30,000 plans puts 30,000 warps rather than 30,000 threads on the device. Trees are env-major
// here (planners/rrt.cpp), so a warp's lanes read consecutive nodes of one tree.
#include <cuda_runtime.h>

#include <cstdint>
#include <cstdlib>
#include <string>

#include "host/buffer.h"
#include "host/cuda_check.h"
#include "host/device_info.h"
#include "host/error.h"
#include "host/parallel_for.h"
#include "planners/rrt.h"
#include "planners/warp_ops.h"

namespace aerobatch {

namespace {

constexpr unsigned kFullMask = 0xffffffffu;
constexpr int kWarpsPerBlock = 4;
// 8 blocks (32 warps) an SM, so at most 64 registers a thread and about 1.1 KB spilled, with the
// plans taken from a queue: the 120,000 plans took 7.48 s on an H100 against 8.39 s at 6 blocks
// without the queue (80 registers), 8.26 s at 8 without it and 8.10 s at 6 with it, bitwise the
// same (bench/RESULTS.md, 2026-12-22). The kernel is latency-bound and gains from every warp
// more; the queue then keeps the slots of blocks whose other warps have finished. The other forms
// stay (6, 4 and 3 blocks; the grid of a plan per warp), picked by AEROBATCH_WARP_BLOCKS_PER_SM
// and AEROBATCH_WARP_QUEUE, for bench_plan --warp-blocks all --warp-queue both to time again as
// the body changes.
constexpr int kMinBlocksPerSm = 8;

struct WarpTeam {
  __device__ __forceinline__ int32_t lane() const { return int32_t(threadIdx.x) & 31; }
  __device__ __forceinline__ int32_t size() const { return 32; }
  __device__ __forceinline__ bool leader() const { return lane() == 0; }
  __device__ __forceinline__ void sync() const { __syncwarp(kFullMask); }
  __device__ __forceinline__ uint32_t ballot(bool pred) const {
    return __ballot_sync(kFullMask, pred);
  }
  __device__ __forceinline__ uint32_t reduce_min(uint32_t v) const {
    return __reduce_min_sync(kFullMask, v);
  }
  __device__ __forceinline__ void min_pair(float* v, int32_t* i) const {
    warp_min_pair(*this, v, i);
  }
  __device__ __forceinline__ int32_t rank_of(bool pred, int32_t* count) const {
    const unsigned mask = __ballot_sync(kFullMask, pred);
    *count = __popc(mask);
    return __popc(mask & ((1u << lane()) - 1u));
  }
  __device__ __forceinline__ float broadcast(float v) const { return __shfl_sync(kFullMask, v, 0); }
  __device__ __forceinline__ int32_t shfl(int32_t v, int32_t src) const {
    return __shfl_sync(kFullMask, v, src);
  }
  __device__ __forceinline__ float shfl(float v, int32_t src) const {
    return __shfl_sync(kFullMask, v, src);
  }
  __device__ __forceinline__ int32_t inclusive_sum(int32_t v) const {
    for (int offset = 1; offset < 32; offset <<= 1) {
      const int32_t o = __shfl_up_sync(kFullMask, v, offset);
      if (lane() >= offset) v += o;
    }
    return v;
  }
  __device__ __forceinline__ void peers(int32_t key, int32_t* rank, int32_t* count,
                                        int32_t* leader) const {
    const unsigned mask = __match_any_sync(kFullMask, key);
    *rank = __popc(mask & ((1u << lane()) - 1u));
    *count = __popc(mask);
    *leader = __ffs(mask) - 1;
  }
  // binary search over the lanes' non-decreasing incl: the number of lanes with incl <= t
  __device__ __forceinline__ int32_t segment_of(int32_t t, int32_t incl) const {
    int32_t o = 0;
    for (int32_t b = 16; b > 0; b >>= 1)
      if (__shfl_sync(kFullMask, incl, o + b - 1) <= t) o += b;
    return o < 31 ? o : 31;
  }
  __device__ __forceinline__ bool sort_pairs(int32_t* idx, float* dist, int64_t base, int64_t ns,
                                             int32_t m, int32_t key_bound) const {
    return warp_sort_pairs(*this, idx, dist, base, ns, m, key_bound);
  }
};

// kMemo: body.params.cell_memo (a kernel of its own, so that the plain one keeps its registers)
template <int MinBlocksPerSm, bool kMemo>
__global__ void __launch_bounds__(32 * kWarpsPerBlock, MinBlocksPerSm)
    rrt_warp_kernel(RrtBody body, int64_t n) {
  const int64_t stride = int64_t(gridDim.x) * kWarpsPerBlock;
  for (int64_t e = int64_t(blockIdx.x) * kWarpsPerBlock + (threadIdx.x >> 5); e < n; e += stride)
    body.run<kMemo>(e, WarpTeam{});
}

// The same plans taken from a queue: each warp of a grid that fits on the device at once takes
// the next plan from a counter when its own ends, the last plan first (a map batch lists RRT's
// runs, its shortest, first, so they fill the tail). In rrt_warp_kernel a block's slot stays
// taken until the longest of its 4 warps' plans ends. A plan's result does not depend on which
// warp ran it, or when.
template <int MinBlocksPerSm, bool kMemo>
__global__ void __launch_bounds__(32 * kWarpsPerBlock, MinBlocksPerSm)
    rrt_warp_queue_kernel(RrtBody body, int64_t n, unsigned long long* next) {
  const WarpTeam team{};
  for (;;) {
    unsigned long long q = 0;
    if (team.leader()) q = atomicAdd(next, 1ull);
    q = __shfl_sync(kFullMask, q, 0);
    if (q >= static_cast<unsigned long long>(n)) return;
    body.run<kMemo>(n - 1 - int64_t(q), team);
  }
}

template <int MinBlocksPerSm, bool kMemo>
void launch_rrt_warp_queue(const RrtBody& body, int64_t n, int64_t blocks_needed) {
  auto kernel = rrt_warp_queue_kernel<MinBlocksPerSm, kMemo>;
  int per_sm = 0;
  AEROBATCH_CUDA_CHECK(
      cudaOccupancyMaxActiveBlocksPerMultiprocessor(&per_sm, kernel, 32 * kWarpsPerBlock, 0));
  const int64_t resident = int64_t(per_sm > 0 ? per_sm : 1) * device_info().multiprocessors;
  const int blocks = int(blocks_needed < resident ? blocks_needed : resident);
  Buffer<unsigned long long> next(Backend::kCuda, 1);
  next.fill_bytes(0);
  kernel<<<blocks, 32 * kWarpsPerBlock>>>(body, n, next.data());
  AEROBATCH_CUDA_CHECK_LAUNCH();
  AEROBATCH_CUDA_CHECK(cudaDeviceSynchronize());  // `next` is freed on return
}

// blocks: the plan-per-warp grid; blocks_needed: a warp per plan, the most the queue's grid takes
template <int MinBlocksPerSm>
void launch_rrt_warp(const RrtBody& body, int64_t n, int blocks, int64_t blocks_needed,
                     bool queue) {
  if (queue && body.params.cell_memo)
    launch_rrt_warp_queue<MinBlocksPerSm, true>(body, n, blocks_needed);
  else if (queue)
    launch_rrt_warp_queue<MinBlocksPerSm, false>(body, n, blocks_needed);
  else if (body.params.cell_memo)
    rrt_warp_kernel<MinBlocksPerSm, true><<<blocks, 32 * kWarpsPerBlock>>>(body, n);
  else
    rrt_warp_kernel<MinBlocksPerSm, false><<<blocks, 32 * kWarpsPerBlock>>>(body, n);
}

}  // namespace

namespace detail {

void plan_warp_cuda(const RrtBody& body_in, int64_t n) {
  if (n <= 0) return;
  RrtBody body = body_in;
  body.near_chunk = near_chunk_from_environment();
  const int64_t blocks_needed = (n + kWarpsPerBlock - 1) / kWarpsPerBlock;
  const int64_t limit = int64_t(cuda_grid_size_limit()) * 4;
  const int blocks = int(blocks_needed < limit ? blocks_needed : limit);
  const char* env = std::getenv("AEROBATCH_WARP_BLOCKS_PER_SM");
  const std::string form = env ? env : "8";
  if (form != "3" && form != "4" && form != "6" && form != "8")
    throw InputError("AEROBATCH_WARP_BLOCKS_PER_SM", quoted(form), "3, 4, 6 or 8 (unset: 8)");
  const char* queue_env = std::getenv("AEROBATCH_WARP_QUEUE");
  const std::string queue_form = queue_env ? queue_env : "on";
  if (queue_form != "on" && queue_form != "off")
    throw InputError("AEROBATCH_WARP_QUEUE", quoted(queue_form), "on or off (unset: on)");
  const bool queue = queue_form == "on";
  if (form == "6")
    launch_rrt_warp<6>(body, n, blocks, blocks_needed, queue);
  else if (form == "3")
    launch_rrt_warp<3>(body, n, blocks, blocks_needed, queue);
  else if (form == "4")
    launch_rrt_warp<4>(body, n, blocks, blocks_needed, queue);
  else
    launch_rrt_warp<kMinBlocksPerSm>(body, n, blocks, blocks_needed, queue);
  AEROBATCH_CUDA_CHECK_LAUNCH();
}

}  // namespace detail

}  // namespace aerobatch
