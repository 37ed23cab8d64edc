// bench/cluster_phases.h on clocks made up so that every figure is known by hand.
#include <gtest/gtest.h>

#include <vector>

#include "bench/cluster_phases.h"

namespace aerobatch::bench {
namespace {

// one block's slots: clocks from `start` by the given phase durations, then the tag
std::vector<long long> block(long long start, const std::vector<long long>& durations, int tag) {
  std::vector<long long> v{start};
  for (long long d : durations) v.push_back(v.back() + d);
  v.push_back(tag);
  return v;
}

void append(std::vector<long long>& all, const std::vector<long long>& b) {
  all.insert(all.end(), b.begin(), b.end());
}

TEST(ClusterPhases, GroupsAndCriticalPath) {
  std::vector<long long> clocks;
  // cluster 0: a pushed block computing a plane, and one computing none that waits longer
  append(clocks, block(100, {10, 20, 30, 40, 5, 50, 1}, 256 + 1));
  append(clocks, block(102, {10, 20, 1, 1, 73, 50, 1}, 256 + 0));
  // cluster 1: the same, all of it 1000 ns later, the first block's pass 1 twice as long
  append(clocks, block(1100, {10, 20, 60, 40, 5, 50, 1}, 256 + 1));
  append(clocks, block(1102, {10, 20, 1, 1, 103, 50, 1}, 256 + 0));
  const PhaseReport r = summarize_phases(clocks, 2);
  ASSERT_EQ(r.groups.size(), 2u);
  // groups ordered by (pushed, planes): the block with no plane first
  EXPECT_EQ(r.groups[0].planes, 0);
  EXPECT_EQ(r.groups[1].planes, 1);
  EXPECT_TRUE(r.groups[0].pushed && r.groups[1].pushed);
  EXPECT_EQ(r.groups[1].blocks, 2);
  EXPECT_DOUBLE_EQ(r.groups[1].median_ns[1], 10);   // staged
  EXPECT_DOUBLE_EQ(r.groups[1].p90_ns[3], 60);      // pass 1: 30 and 60, the upper by rank
  EXPECT_DOUBLE_EQ(r.groups[0].median_ns[5], 103);  // columns: 73 and 103, nearest rank 0.5
  EXPECT_EQ(r.path.clusters, 2);
  // cluster 0: start 100, last pass 2 at 200 (the first block), last columns at 207 and last
  // pass 3 at 257 (the second), end 258; cluster 1: start 1100, pass 2 at 1230, columns at
  // 1237, pass 3 at 1287, end 1288. Medians of two by nearest rank: the larger.
  EXPECT_DOUBLE_EQ(r.path.to_last_pass2, 130);
  EXPECT_DOUBLE_EQ(r.path.to_last_columns, 7);
  EXPECT_DOUBLE_EQ(r.path.to_last_pass3, 50);
  EXPECT_DOUBLE_EQ(r.path.total, 188);
}

TEST(ClusterPhases, RejectsPartialClusters) {
  std::vector<long long> clocks;
  append(clocks, block(0, {1, 1, 1, 1, 1, 1, 1}, 1));
  EXPECT_THROW(summarize_phases(clocks, 2), std::invalid_argument);
  clocks.pop_back();
  EXPECT_THROW(summarize_phases(clocks, 1), std::invalid_argument);
}

}  // namespace
}  // namespace aerobatch::bench
