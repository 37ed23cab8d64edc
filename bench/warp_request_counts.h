// How many requests, 128-byte lines and 32-byte sectors a warp's loads come to: the counting that
// the CPU models of the L1's work share (bench/render_warp_requests.h, bench/edge_warp_requests.h).
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

namespace aerobatch::bench {

struct RequestCounts {
  int64_t requests = 0, lines = 0, sectors = 0;
};

// The distinct units of `unit` bytes among `bytes` (sorted in place).
inline int64_t distinct_units(std::vector<uint64_t>& bytes, uint64_t unit) {
  for (uint64_t& b : bytes) b = b / unit * unit;
  std::sort(bytes.begin(), bytes.end());
  return std::unique(bytes.begin(), bytes.end()) - bytes.begin();
}

// One load instruction of a warp, its active lanes' addresses in `bytes` (or offsets from a 128 B
// aligned base): one request, its distinct sectors, then lines; `bytes` is cleared for the next.
// None: no request.
inline void count_request(std::vector<uint64_t>& bytes, RequestCounts& c) {
  if (bytes.empty()) return;
  ++c.requests;
  c.sectors += distinct_units(bytes, 32);
  c.lines += distinct_units(bytes, 128);  // sectors' starts map to their lines' as the bytes' would
  bytes.clear();
}

}  // namespace aerobatch::bench
