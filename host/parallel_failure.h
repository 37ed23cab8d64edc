// ParallelFailure: the exception of the lowest-numbered failing item of a parallel loop, kept
// to be rethrown after the loop. An exception that leaves an OpenMP region terminates the
// program, so a loop whose items may throw (a bad_alloc while formatting, a bad record) runs each
// item through guard() and calls rethrow_if_failed() once the region has ended.
//
// The lowest item, not the first in time, so that the error a user sees does not depend on the
// thread count or the schedule; items above a recorded failure are skipped (their work would be
// thrown away), items below it still run, since one of them may fail too and take its place.
#pragma once

#include <atomic>
#include <cstdint>
#include <exception>
#include <limits>
#include <mutex>
#include <utility>

namespace aerobatch {

class ParallelFailure {
 public:
  // Runs f() unless an item below `item` has already failed; keeps what f throws.
  template <class F>
  void guard(int64_t item, F&& f) noexcept {
    if (item > lowest_.load(std::memory_order_relaxed)) return;
    try {
      std::forward<F>(f)();
    } catch (...) {
      record(item, std::current_exception());
    }
  }

  bool failed() const { return lowest_.load() != kNone; }

  // After the parallel region: rethrows the lowest failing item's exception, if any.
  void rethrow_if_failed() const {
    if (first_) std::rethrow_exception(first_);
  }

 private:
  static constexpr int64_t kNone = std::numeric_limits<int64_t>::max();

  void record(int64_t item, std::exception_ptr e) noexcept {
    std::lock_guard<std::mutex> lock(mutex_);
    if (item < lowest_.load(std::memory_order_relaxed)) {
      lowest_.store(item);
      first_ = std::move(e);
    }
  }

  std::mutex mutex_;
  std::atomic<int64_t> lowest_{kNone};
  std::exception_ptr first_;
};

}  // namespace aerobatch
