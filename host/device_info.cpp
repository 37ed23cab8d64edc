#include "host/device_info.h"

#include <omp.h>

#include <fstream>

#include "host/cuda_check.h"

namespace aerobatch {

DeviceInfo device_info() {
  DeviceInfo info;
#if AEROBATCH_WITH_CUDA
  // Read once: the device does not change under a running process.
  static const DeviceInfo cached = [] {
    DeviceInfo d;
    int count = 0;
    if (cudaGetDeviceCount(&count) != cudaSuccess || count == 0) {
      (void)cudaGetLastError();
      return d;
    }
    int dev = 0;
    cudaDeviceProp p{};
    if (cudaGetDevice(&dev) != cudaSuccess || cudaGetDeviceProperties(&p, dev) != cudaSuccess) {
      (void)cudaGetLastError();
      return d;
    }
    d.present = true;
    d.name = p.name;
    d.compute_major = p.major;
    d.compute_minor = p.minor;
    d.multiprocessors = p.multiProcessorCount;
    d.global_memory_bytes = p.totalGlobalMem;
    d.l2_bytes = uint64_t(p.l2CacheSize);
    d.max_shared_per_block_optin = int(p.sharedMemPerBlockOptin);
    d.shared_per_multiprocessor = int(p.sharedMemPerMultiprocessor);
    d.reserved_shared_per_block = int(p.reservedSharedMemPerBlock);
    return d;
  }();
  info = cached;
#endif
  return info;
}

std::string cpu_model_name() {
  std::ifstream in("/proc/cpuinfo");
  const std::string key = "model name";
  for (std::string line; std::getline(in, line);) {
    if (line.compare(0, key.size(), key) != 0) continue;
    const size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    const size_t start = line.find_first_not_of(" \t", colon + 1);
    if (start != std::string::npos) return line.substr(start);
  }
  return "unknown";
}

std::string describe_backend_location(bool cuda) {
  if (cuda) {
    const DeviceInfo d = device_info();
    return "cuda: " + d.name + " (sm_" + std::to_string(d.compute_major) +
           std::to_string(d.compute_minor) + ", " + std::to_string(d.multiprocessors) + " SMs)";
  }
  return "cpu: " + std::to_string(omp_get_max_threads()) + " OpenMP threads";
}

int omp_thread_count() { return omp_get_max_threads(); }
int omp_thread_index() { return omp_get_thread_num(); }

#if AEROBATCH_WITH_CUDA
namespace detail {
int cuda_grid_size_limit() {
  static const int limit = [] {
    const int sms = device_info().multiprocessors;
    return (sms > 0 ? sms : 1) * 32;  // 32 blocks of 256 per SM: a few full waves
  }();
  return limit;
}
}  // namespace detail
#endif

}  // namespace aerobatch
