// Timing helpers shared by the benchmark programs: medians of repeated runs after a warm-up, and
// the device's copy bandwidth measured in the same process (the ceiling figures are set against).
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "host/buffer.h"
#include "host/cuda_check.h"
#include "host/timer.h"

namespace aerobatch::bench {

struct Stats {
  double median_ms = 0, min_ms = 0, max_ms = 0;
};

// Runs `work` once to warm up (module load, first touch, caches), then `reps` timed times: CUDA
// events on the CUDA backend, a steady clock on the CPU.
template <class F>
Stats time_reps(Backend b, int reps, const F& work) {
  work();
  std::vector<double> ms;
  Timer timer(b);
  for (int r = 0; r < reps; ++r) {
    timer.start();
    work();
    ms.push_back(timer.stop_ms());
  }
  std::sort(ms.begin(), ms.end());
  return {ms[ms.size() / 2], ms.front(), ms.back()};
}

// Device-to-device copy bandwidth of a 1 GiB buffer, counting bytes read plus bytes written.
inline double copy_bandwidth_gbps(int reps) {
#if AEROBATCH_WITH_CUDA
  const size_t bytes = size_t(1) << 30;
  Buffer<uint8_t> a(Backend::kCuda, int64_t(bytes)), b(Backend::kCuda, int64_t(bytes));
  a.fill_bytes(1);
  const Stats s = time_reps(Backend::kCuda, reps, [&] {
    AEROBATCH_CUDA_CHECK(cudaMemcpyAsync(b.data(), a.data(), bytes, cudaMemcpyDeviceToDevice));
  });
  return 2.0 * double(bytes) / (s.median_ms * 1e6);
#else
  (void)reps;
  return 0.0;
#endif
}

}  // namespace aerobatch::bench
