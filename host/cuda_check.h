// CUDA error checks that throw with file, line and the failing call (tcnn's CUDA_CHECK_THROW).
#pragma once

#include <stdexcept>
#include <string>

#if AEROBATCH_WITH_CUDA
#include <cuda_runtime.h>

namespace aerobatch::detail {
[[noreturn]] inline void throw_cuda_error(cudaError_t err, const char* call, const char* file,
                                          int line) {
  throw std::runtime_error(std::string(file) + ":" + std::to_string(line) + ": " + call +
                           " failed: " + cudaGetErrorName(err) + ": " + cudaGetErrorString(err));
}
}  // namespace aerobatch::detail

#define AEROBATCH_CUDA_CHECK(call)                                               \
  do {                                                                           \
    const cudaError_t ab_err_ = (call);                                          \
    if (ab_err_ != cudaSuccess)                                                  \
      ::aerobatch::detail::throw_cuda_error(ab_err_, #call, __FILE__, __LINE__); \
  } while (0)

// After a launch: the launch error now, and in debug builds the execution error too.
#ifndef NDEBUG
#define AEROBATCH_CUDA_CHECK_LAUNCH()              \
  do {                                             \
    AEROBATCH_CUDA_CHECK(cudaGetLastError());      \
    AEROBATCH_CUDA_CHECK(cudaDeviceSynchronize()); \
  } while (0)
#else
#define AEROBATCH_CUDA_CHECK_LAUNCH() AEROBATCH_CUDA_CHECK(cudaGetLastError())
#endif
#endif  // AEROBATCH_WITH_CUDA
