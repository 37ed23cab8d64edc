#include "host/memory.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>

#include "host/cuda_check.h"
#include "host/error.h"

namespace aerobatch {

namespace {
struct Counters {
  std::atomic<uint64_t> current{0};
  std::atomic<uint64_t> peak{0};
};
Counters& counters(Backend b) {
  static Counters cpu, cuda;
  return b == Backend::kCuda ? cuda : cpu;
}
}  // namespace

namespace detail {
void record_alloc(Backend b, uint64_t bytes) {
  Counters& c = counters(b);
  const uint64_t now = c.current.fetch_add(bytes) + bytes;
  uint64_t peak = c.peak.load();
  while (now > peak && !c.peak.compare_exchange_weak(peak, now)) {
  }
}
void record_free(Backend b, uint64_t bytes) { counters(b).current.fetch_sub(bytes); }
}  // namespace detail

MemoryUsage memory_usage(Backend b) {
  return {counters(b).current.load(), counters(b).peak.load()};
}

void reset_peak_memory(Backend b) { counters(b).peak.store(counters(b).current.load()); }

uint64_t available_memory_bytes(Backend b) {
  if (b == Backend::kCuda) {
#if AEROBATCH_WITH_CUDA
    size_t free_bytes = 0, total_bytes = 0;
    AEROBATCH_CUDA_CHECK(cudaMemGetInfo(&free_bytes, &total_bytes));
    return free_bytes;
#else
    return 0;
#endif
  }
  const long pages = sysconf(_SC_AVPHYS_PAGES);
  const long page_size = sysconf(_SC_PAGESIZE);
  if (pages <= 0 || page_size <= 0) return UINT64_MAX;  // unknown: let the allocator decide
  return uint64_t(pages) * uint64_t(page_size);
}

void require_memory(Backend b, uint64_t bytes, const std::string& field, const std::string& value) {
  const uint64_t available = available_memory_bytes(b);
  if (bytes > available) {
    throw InputError(field, value + " (needs " + format_bytes(bytes) + ")",
                     "a size that fits in the " + format_bytes(available) + " of " +
                         backend_name(b) + " memory available");
  }
}

uint64_t checked_mul(uint64_t a, uint64_t b, const std::string& field, const std::string& value) {
  if (a != 0 && b > UINT64_MAX / a) throw InputError(field, value, "a size that fits in 64 bits");
  return a * b;
}

std::string format_bytes(uint64_t bytes) {
  char buf[64];
  if (bytes >= (uint64_t(1) << 30))
    std::snprintf(buf, sizeof buf, "%.2f GiB", double(bytes) / double(uint64_t(1) << 30));
  else if (bytes >= (uint64_t(1) << 20))
    std::snprintf(buf, sizeof buf, "%.2f MiB", double(bytes) / double(uint64_t(1) << 20));
  else
    std::snprintf(buf, sizeof buf, "%llu B", static_cast<unsigned long long>(bytes));
  return buf;
}

}  // namespace aerobatch
