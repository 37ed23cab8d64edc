// The RRT family with a warp per env (RrtBody::run with a WarpTeam): the tree scans that dominate
// an iteration (nearest node, near ball, best rescan) run 32 nodes at a time, and a sweep of
// 30,000 plans puts 30,000 warps rather than 30,000 threads on the device. Trees are env-major
// here (planners/rrt.cpp), so a warp's lanes read consecutive nodes of one tree.
#include <cuda_runtime.h>

#include "host/cuda_check.h"
#include "host/parallel_for.h"
#include "planners/rrt.h"

namespace aerobatch {

namespace {

constexpr unsigned kFullMask = 0xffffffffu;
constexpr int kWarpsPerBlock = 4;
// 4 blocks (16 warps) an SM, so at most 128 registers a thread: the kernel is latency-bound, and
// the same code at 150 registers (12 warps) was 9 % slower on an H100 (bench/RESULTS.md)
constexpr int kMinBlocksPerSm = 4;

struct WarpTeam {
  __device__ __forceinline__ int32_t lane() const { return int32_t(threadIdx.x) & 31; }
  __device__ __forceinline__ int32_t size() const { return 32; }
  __device__ __forceinline__ bool leader() const { return lane() == 0; }
  __device__ __forceinline__ void sync() const { __syncwarp(kFullMask); }
  __device__ __forceinline__ void min_pair(float* v, int32_t* i) const {
    for (int offset = 16; offset > 0; offset >>= 1) {
      const float ov = __shfl_xor_sync(kFullMask, *v, offset);
      const int32_t oi = __shfl_xor_sync(kFullMask, *i, offset);
      if (pair_less(ov, oi, *v, *i)) {
        *v = ov;
        *i = oi;
      }
    }
  }
  __device__ __forceinline__ int32_t rank_of(bool pred, int32_t* count) const {
    const unsigned mask = __ballot_sync(kFullMask, pred);
    *count = __popc(mask);
    return __popc(mask & ((1u << lane()) - 1u));
  }
  __device__ __forceinline__ int32_t broadcast(int32_t v) const {
    return __shfl_sync(kFullMask, v, 0);
  }
  __device__ __forceinline__ float broadcast(float v) const { return __shfl_sync(kFullMask, v, 0); }
};

__global__ void __launch_bounds__(32 * kWarpsPerBlock, kMinBlocksPerSm)
    rrt_warp_kernel(RrtBody body, int64_t n) {
  const int64_t stride = int64_t(gridDim.x) * kWarpsPerBlock;
  for (int64_t e = int64_t(blockIdx.x) * kWarpsPerBlock + (threadIdx.x >> 5); e < n; e += stride)
    body.run(e, WarpTeam{});
}

}  // namespace

namespace detail {

void plan_warp_cuda(const RrtBody& body, int64_t n) {
  if (n <= 0) return;
  const int64_t blocks_needed = (n + kWarpsPerBlock - 1) / kWarpsPerBlock;
  const int64_t limit = int64_t(cuda_grid_size_limit()) * 4;
  const int blocks = int(blocks_needed < limit ? blocks_needed : limit);
  rrt_warp_kernel<<<blocks, 32 * kWarpsPerBlock>>>(body, n);
  AEROBATCH_CUDA_CHECK_LAUNCH();
}

}  // namespace detail

}  // namespace aerobatch
