// parallel_for(backend, n, body): runs body(i) for i in [0, n) as a grid-stride CUDA launch or an
// OpenMP loop. `body` is a trivially copyable functor with an AB_HD call operator taking int64_t.
//
// In a CUDA build, every translation unit that includes this header must be compiled by nvcc
// (CMake sets LANGUAGE CUDA on them), otherwise the CUDA branch would silently be missing.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <type_traits>

#include "host/backend.h"
#include "host/cuda_check.h"
#include "kernels/core/host_device.h"

#if AEROBATCH_WITH_CUDA && !defined(__CUDACC__)
#error "host/parallel_for.h needs nvcc in a CUDA build: set LANGUAGE CUDA on this source"
#endif

namespace aerobatch {

#if AEROBATCH_WITH_CUDA
namespace detail {
template <class Body>
__global__ void grid_stride_kernel(int64_t n, Body body) {
  const int64_t stride = int64_t(gridDim.x) * blockDim.x;
  for (int64_t i = int64_t(blockIdx.x) * blockDim.x + threadIdx.x; i < n; i += stride) body(i);
}
// The same with a register budget: at least MinBlocks blocks of 256 threads resident per SM
// (ptxas caps registers at 65536 / (256 MinBlocks) a thread). For register-heavy bodies, where
// the default leaves one block of 8 warps per SM: more warps hide more memory latency, at the
// price of spills if the cap is too tight (ptxas -v says).
template <int MinBlocks, class Body>
__global__ void __launch_bounds__(256, MinBlocks) grid_stride_bounded_kernel(int64_t n, Body body) {
  const int64_t stride = int64_t(gridDim.x) * blockDim.x;
  for (int64_t i = int64_t(blockIdx.x) * blockDim.x + threadIdx.x; i < n; i += stride) body(i);
}
int cuda_grid_size_limit();  // a few waves of blocks: enough to fill the device

template <class Body>
__global__ void grid_stride_slots_kernel(int64_t n, Body body) {
  const int64_t stride = int64_t(gridDim.x) * blockDim.x;
  const int64_t slot = int64_t(blockIdx.x) * blockDim.x + threadIdx.x;
  for (int64_t i = slot; i < n; i += stride) body(i, slot);
}

template <class Body>
__global__ void rows_kernel(int64_t n_outer, int32_t n_planes, int32_t row_len, Body body) {
  for (int64_t outer = blockIdx.x; outer < n_outer; outer += gridDim.x)
    for (int32_t plane = blockIdx.y * blockDim.y + threadIdx.y; plane < n_planes;
         plane += gridDim.y * blockDim.y)
      for (int32_t x = threadIdx.x; x < row_len; x += blockDim.x) body(outer, plane, x);
}
}  // namespace detail
#endif

int omp_thread_count();
int omp_thread_index();

template <class Body>
void parallel_for(Backend backend, int64_t n, const Body& body) {
  static_assert(std::is_trivially_copyable<Body>::value, "kernel bodies are copied to the device");
  if (n <= 0) return;
  if (backend == Backend::kCuda) {
#if AEROBATCH_WITH_CUDA
    constexpr int kBlock = 256;
    const int64_t blocks_needed = (n + kBlock - 1) / kBlock;
    const int64_t limit = detail::cuda_grid_size_limit();
    const int blocks = int(blocks_needed < limit ? blocks_needed : limit);
    detail::grid_stride_kernel<<<blocks, kBlock>>>(n, body);
    AEROBATCH_CUDA_CHECK_LAUNCH();
    return;
#else
    throw std::runtime_error("parallel_for: this build has no CUDA backend");
#endif
  }
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < n; ++i) body(i);
}

// parallel_for with the CUDA launch's register budget of grid_stride_bounded_kernel<MinBlocks>
// (MinBlocks 1 is parallel_for itself); the CPU path is parallel_for's.
template <int MinBlocks, class Body>
void parallel_for_bounded(Backend backend, int64_t n, const Body& body) {
  static_assert(MinBlocks >= 1 && MinBlocks <= 8, "1..8 blocks of 256 threads per SM");
  if (MinBlocks == 1 || backend != Backend::kCuda || n <= 0) {
    parallel_for(backend, n, body);
    return;
  }
#if AEROBATCH_WITH_CUDA
  constexpr int kBlock = 256;
  const int64_t blocks_needed = (n + kBlock - 1) / kBlock;
  const int64_t limit = detail::cuda_grid_size_limit();
  const int blocks = int(blocks_needed < limit ? blocks_needed : limit);
  detail::grid_stride_bounded_kernel<MinBlocks><<<blocks, kBlock>>>(n, body);
  AEROBATCH_CUDA_CHECK_LAUNCH();
#endif
}

// body(outer, plane, x) over a batch of rows: outer in [0, n_outer) (an env), plane in
// [0, n_planes) (a row of that env), x in [0, row_len). On the GPU a warp covers consecutive x of
// one row, so per-voxel writes coalesce and no thread divides a 64-bit index.
template <class Body>
void parallel_for_rows(Backend backend, int64_t n_outer, int32_t n_planes, int32_t row_len,
                       const Body& body) {
  static_assert(std::is_trivially_copyable<Body>::value, "kernel bodies are copied to the device");
  if (n_outer <= 0 || n_planes <= 0 || row_len <= 0) return;
  if (backend == Backend::kCuda) {
#if AEROBATCH_WITH_CUDA
    // few, long-lived blocks: each walks many planes (tiny blocks cost more to schedule than
    // the work they do)
    const dim3 block(32, 8);
    const int64_t planes_blocks = (int64_t(n_planes) + block.y - 1) / block.y;
    const dim3 grid(unsigned(n_outer < 65536 * 32 ? n_outer : 65536 * 32),
                    unsigned(planes_blocks < 8 ? planes_blocks : 8));
    detail::rows_kernel<<<grid, block>>>(n_outer, n_planes, row_len, body);
    AEROBATCH_CUDA_CHECK_LAUNCH();
    return;
#else
    throw std::runtime_error("parallel_for_rows: this build has no CUDA backend");
#endif
  }
  const int64_t rows = n_outer * n_planes;
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    const int64_t outer = r / n_planes;
    const int32_t plane = int32_t(r - outer * n_planes);
    for (int32_t x = 0; x < row_len; ++x) body(outer, plane, x);
  }
}

// The number of slots parallel_for_slots(backend, n, max_slots, ...) hands out: size per-slot
// scratch with it.
inline int64_t slot_count(Backend backend, int64_t n, int64_t max_slots) {
  if (backend == Backend::kCuda) {
    constexpr int64_t kBlock = 256;
    const int64_t want = n < max_slots ? n : max_slots;
    return ((want + kBlock - 1) / kBlock) * kBlock;
  }
  return omp_thread_count();
}

// Like parallel_for, but body(i, slot) also receives a slot in [0, slot_count(...)) that no item
// running at the same time shares: per-slot scratch without an allocation per item.
template <class Body>
void parallel_for_slots(Backend backend, int64_t n, int64_t max_slots, const Body& body) {
  static_assert(std::is_trivially_copyable<Body>::value, "kernel bodies are copied to the device");
  if (n <= 0) return;
  if (backend == Backend::kCuda) {
#if AEROBATCH_WITH_CUDA
    constexpr int kBlock = 256;
    const int blocks = int(slot_count(backend, n, max_slots) / kBlock);
    detail::grid_stride_slots_kernel<<<blocks, kBlock>>>(n, body);
    AEROBATCH_CUDA_CHECK_LAUNCH();
    return;
#else
    throw std::runtime_error("parallel_for_slots: this build has no CUDA backend");
#endif
  }
  (void)max_slots;  // the CPU uses one slot per OpenMP thread
#pragma omp parallel
  {
    const int64_t slot = omp_thread_index();
#pragma omp for schedule(static)
    for (int64_t i = 0; i < n; ++i) body(i, slot);
  }
}

}  // namespace aerobatch
