#include "host/buffer.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#include "host/cuda_check.h"
#include "host/memory.h"

namespace aerobatch::detail {

namespace {
constexpr size_t kHostAlignment = 64;  // a cache line: OpenMP threads never share one at edges

#if !AEROBATCH_WITH_CUDA
[[noreturn]] void throw_no_cuda() { throw std::runtime_error("this build has no CUDA backend"); }
#endif
}  // namespace

void* backend_alloc(Backend b, size_t bytes) {
  void* p = nullptr;
  if (b == Backend::kCuda) {
#if AEROBATCH_WITH_CUDA
    const cudaError_t err = cudaMalloc(&p, bytes);
    if (err != cudaSuccess) {
      (void)cudaGetLastError();  // clear the sticky-free error so later calls work
      throw std::runtime_error("cudaMalloc of " + format_bytes(bytes) +
                               " failed: " + cudaGetErrorString(err));
    }
#else
    throw_no_cuda();
#endif
  } else {
    const size_t rounded = (bytes + kHostAlignment - 1) / kHostAlignment * kHostAlignment;
    p = std::aligned_alloc(kHostAlignment, rounded);
    if (!p) throw std::runtime_error("host allocation of " + format_bytes(bytes) + " failed");
  }
  record_alloc(b, bytes);
  return p;
}

void backend_free(Backend b, void* p, size_t bytes) noexcept {
  if (!p) return;
  if (b == Backend::kCuda) {
#if AEROBATCH_WITH_CUDA
    const cudaError_t err = cudaFree(p);
    if (err != cudaSuccess)
      std::fprintf(stderr, "warning: cudaFree: %s\n", cudaGetErrorString(err));
#endif
  } else {
    std::free(p);
  }
  record_free(b, bytes);
}

void backend_copy(Backend dst_b, void* dst, Backend src_b, const void* src, size_t bytes) {
  if (bytes == 0) return;
  if (dst_b == Backend::kCpu && src_b == Backend::kCpu) {
    std::memcpy(dst, src, bytes);
    return;
  }
#if AEROBATCH_WITH_CUDA
  const cudaMemcpyKind kind =
      dst_b == Backend::kCuda
          ? (src_b == Backend::kCuda ? cudaMemcpyDeviceToDevice : cudaMemcpyHostToDevice)
          : cudaMemcpyDeviceToHost;
  AEROBATCH_CUDA_CHECK(cudaMemcpy(dst, src, bytes, kind));
#else
  throw_no_cuda();
#endif
}

void backend_fill_bytes(Backend b, void* p, unsigned char value, size_t bytes) {
  if (bytes == 0) return;
  if (b == Backend::kCpu) {
    std::memset(p, value, bytes);
    return;
  }
#if AEROBATCH_WITH_CUDA
  AEROBATCH_CUDA_CHECK(cudaMemset(p, value, bytes));
#else
  throw_no_cuda();
#endif
}

void backend_synchronize(Backend b) {
#if AEROBATCH_WITH_CUDA
  if (b == Backend::kCuda) AEROBATCH_CUDA_CHECK(cudaDeviceSynchronize());
#else
  (void)b;
#endif
}

}  // namespace aerobatch::detail
