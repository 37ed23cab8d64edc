// Memory accounting: bytes held per backend now and at peak, and the check that refuses a batch
// that cannot fit before anything is allocated (never left to an out-of-memory crash).
#pragma once

#include <cstdint>
#include <string>

#include "host/backend.h"

namespace aerobatch {

struct MemoryUsage {
  uint64_t current_bytes = 0;
  uint64_t peak_bytes = 0;
};

MemoryUsage memory_usage(Backend b);
void reset_peak_memory(Backend b);

// Bytes the backend can still give: free device memory for CUDA, available RAM for the CPU.
uint64_t available_memory_bytes(Backend b);

// Throws InputError(field, value, ...) when `bytes` (what the request needs) exceed what is
// available. `value` is the user's request in their words (for example "--count 100000").
void require_memory(Backend b, uint64_t bytes, const std::string& field, const std::string& value);

// a * b, or throws InputError(field, value, "a size that fits in 64 bits") on overflow.
uint64_t checked_mul(uint64_t a, uint64_t b, const std::string& field, const std::string& value);

std::string format_bytes(uint64_t bytes);

namespace detail {
void record_alloc(Backend b, uint64_t bytes);
void record_free(Backend b, uint64_t bytes);
}  // namespace detail

}  // namespace aerobatch
