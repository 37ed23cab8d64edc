#include "host/timer.h"

#include <chrono>
#include <stdexcept>

#include "host/cuda_check.h"

namespace aerobatch {

namespace {
double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

Timer::Timer(Backend backend) : backend_(backend) {
#if AEROBATCH_WITH_CUDA
  if (backend_ == Backend::kCuda) {
    cudaEvent_t a, b;
    AEROBATCH_CUDA_CHECK(cudaEventCreate(&a));
    AEROBATCH_CUDA_CHECK(cudaEventCreate(&b));
    start_event_ = a;
    stop_event_ = b;
  }
#else
  if (backend_ == Backend::kCuda) throw std::runtime_error("this build has no CUDA backend");
#endif
}

Timer::~Timer() {
#if AEROBATCH_WITH_CUDA
  if (start_event_) cudaEventDestroy(static_cast<cudaEvent_t>(start_event_));
  if (stop_event_) cudaEventDestroy(static_cast<cudaEvent_t>(stop_event_));
#endif
}

void Timer::start() {
#if AEROBATCH_WITH_CUDA
  if (backend_ == Backend::kCuda) {
    AEROBATCH_CUDA_CHECK(cudaEventRecord(static_cast<cudaEvent_t>(start_event_)));
    return;
  }
#endif
  host_start_s_ = now_s();
}

double Timer::stop_ms() {
#if AEROBATCH_WITH_CUDA
  if (backend_ == Backend::kCuda) {
    auto stop = static_cast<cudaEvent_t>(stop_event_);
    AEROBATCH_CUDA_CHECK(cudaEventRecord(stop));
    AEROBATCH_CUDA_CHECK(cudaEventSynchronize(stop));
    float ms = 0.0f;
    AEROBATCH_CUDA_CHECK(cudaEventElapsedTime(&ms, static_cast<cudaEvent_t>(start_event_), stop));
    return double(ms);
  }
#endif
  return (now_s() - host_start_s_) * 1e3;
}

}  // namespace aerobatch
