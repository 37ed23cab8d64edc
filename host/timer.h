// Timers: CUDA events around device work (asynchronous work needs device-side timestamps) and a
// steady host clock for the CPU backend. Both report milliseconds.
#pragma once

#include "host/backend.h"

namespace aerobatch {

class Timer {
 public:
  explicit Timer(Backend backend);
  ~Timer();
  Timer(const Timer&) = delete;
  Timer& operator=(const Timer&) = delete;
  void start();
  double stop_ms();  // waits for the timed work to finish

 private:
  Backend backend_;
  [[maybe_unused]] void* start_event_ = nullptr;  // cudaEvent_t; unused in CPU-only builds
  [[maybe_unused]] void* stop_event_ = nullptr;
  double host_start_s_ = 0.0;
};

}  // namespace aerobatch
