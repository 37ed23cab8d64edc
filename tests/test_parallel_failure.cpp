// ParallelFailure (host/parallel_failure.h): an exception thrown by an item of an OpenMP loop
// comes out of the loop, the lowest failing item's whatever the thread count, and every item
// below it ran.
#include <gtest/gtest.h>
#include <omp.h>

#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

#include "host/parallel_failure.h"

namespace aerobatch {
namespace {

// Runs items [0, n) on `threads` threads, item i throwing when fails(i); counts the runs.
template <class Fails>
void run_loop(int64_t n, int threads, const Fails& fails, std::vector<std::atomic<int>>& runs) {
  ParallelFailure failure;
#pragma omp parallel for schedule(dynamic, 7) num_threads(threads)
  for (int64_t i = 0; i < n; ++i) {
    failure.guard(i, [&] {
      runs[size_t(i)].fetch_add(1);
      if (fails(i)) throw std::runtime_error("item " + std::to_string(i));
    });
  }
  failure.rethrow_if_failed();
}

TEST(ParallelFailure, NoFailureRunsEveryItemOnce) {
  const int64_t n = 5000;
  std::vector<std::atomic<int>> runs(n);
  EXPECT_NO_THROW(run_loop(
      n, 4, [](int64_t) { return false; }, runs));
  for (int64_t i = 0; i < n; ++i) ASSERT_EQ(runs[size_t(i)].load(), 1) << "item " << i;
}

TEST(ParallelFailure, TheLowestFailingItemWinsAndEveryItemBelowItRan) {
  const int64_t n = 20000;
  for (int threads : {1, 2, 4, 8}) {
    for (int trial = 0; trial < 20; ++trial) {
      std::vector<std::atomic<int>> runs(n);
      // failures spread over the range, the lowest one late in a static split of it
      const auto fails = [](int64_t i) { return i == 17003 || i == 9001 || i == 12345; };
      try {
        run_loop(n, threads, fails, runs);
        FAIL() << "no exception came out of the loop";
      } catch (const std::runtime_error& e) {
        EXPECT_EQ(std::string(e.what()), "item 9001") << threads << " threads";
      }
      for (int64_t i = 0; i <= 9001; ++i)
        ASSERT_EQ(runs[size_t(i)].load(), 1) << "item " << i << ", " << threads << " threads";
      for (int64_t i = 9002; i < n; ++i) ASSERT_LE(runs[size_t(i)].load(), 1) << "item " << i;
    }
  }
}

TEST(ParallelFailure, CarriesExceptionsOfAnyType) {
  ParallelFailure failure;
#pragma omp parallel for num_threads(2)
  for (int i = 0; i < 100; ++i)
    failure.guard(i, [&] {
      if (i == 42) throw 42;
    });
  EXPECT_TRUE(failure.failed());
  try {
    failure.rethrow_if_failed();
    FAIL() << "nothing rethrown";
  } catch (int v) {
    EXPECT_EQ(v, 42);
  }
}

}  // namespace
}  // namespace aerobatch
