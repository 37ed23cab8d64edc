// Load policies for the field types of kernels/trace that note every address they read, for the
// benches' footprint replays on the CPU (bench/render_footprint.h, bench/edge_footprint.h). A
// replay points `active_recorder` at its own recorder on its thread, watches one env's field and
// codes, and runs the same per-ray or per-edge function as the kernels, with these loads.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

namespace aerobatch::bench {

struct LoadRecorder {
  uint64_t float_first = 0, code_first = 0;    // the watched env's first 32-byte sectors
  std::vector<uint8_t> float_seen, code_seen;  // a flag per sector, set by every load
  std::vector<uint64_t> trail;                 // every sector loaded, with keep_trail
  std::vector<uintptr_t> addresses;            // every float address loaded, with keep_addresses
  bool keep_trail = false, keep_addresses = false;
  int64_t float_loads = 0, code_loads = 0;

  static uint64_t sector(const void* p) { return uint64_t(reinterpret_cast<uintptr_t>(p)) / 32; }
  void note_in(const void* p, uint64_t first, std::vector<uint8_t>& seen, int64_t& loads) {
    const uint64_t s = sector(p);
    seen[size_t(s - first)] = 1;
    if (keep_trail) trail.push_back(s);
    ++loads;
  }

  // One env's field (and codes, or null) of `voxels` each; the flags cleared.
  void watch(const float* field, const uint8_t* code, int64_t voxels) {
    float_first = sector(field);
    float_seen.assign(size_t(sector(field + voxels - 1) - float_first + 1), 0);
    code_seen.clear();
    if (code) {
      code_first = sector(code);
      code_seen.assign(size_t(sector(code + voxels - 1) - code_first + 1), 0);
    }
  }
  // Distinct sectors in the trail since it was last taken (float and code sectors never share
  // one: they lie in different buffers); the trail is cleared.
  int64_t take_trail() {
    std::sort(trail.begin(), trail.end());
    const int64_t n = std::unique(trail.begin(), trail.end()) - trail.begin();
    trail.clear();
    return n;
  }
  void note(const float* p) {
    if (keep_addresses) addresses.push_back(reinterpret_cast<uintptr_t>(p));
    note_in(p, float_first, float_seen, float_loads);
  }
  void note(const uint8_t* p) { note_in(p, code_first, code_seen, code_loads); }
  static int64_t count(const std::vector<uint8_t>& seen) {
    return std::count(seen.begin(), seen.end(), uint8_t(1));
  }
};

inline thread_local LoadRecorder* active_recorder = nullptr;

// A load of T (float corners or uint8 codes) that notes its sector in the active recorder.
template <class T>
struct RecordingLoadOf {
  T operator()(const T* p) const {
    active_recorder->note(p);
    return *p;
  }
};
using RecordingLoad = RecordingLoadOf<float>;
using RecordingByteLoad = RecordingLoadOf<uint8_t>;

}  // namespace aerobatch::bench
