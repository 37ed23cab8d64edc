// The cluster EDT's shared-memory layout (kernels/esdf/cluster_layout.h) against what the kernel
// (envs/esdf_cluster.cu) needs of it, over every grid of a sweep of shapes, shared-memory limits
// and cluster bounds: each region holds what the kernel puts there, the regions the kernel uses
// at the same time do not overlap, every vector access is aligned, and it all fits the limit.
#include <gtest/gtest.h>

#include <string>

#include "kernels/esdf/cluster_layout.h"

namespace aerobatch::edt_cluster {
namespace {

// A byte range [begin, end) of the block's shared memory.
struct Range {
  size_t begin, end;
};
bool disjoint(Range a, Range b) { return a.end <= b.begin || b.end <= a.begin; }

std::string describe(GridShape s, size_t limit, int max_cluster, int stack, bool table) {
  return std::to_string(s.nx) + "x" + std::to_string(s.ny) + "x" + std::to_string(s.nz) +
         " limit " + std::to_string(limit) + " cluster <= " + std::to_string(max_cluster) +
         " stack " + std::to_string(stack) + (table ? " table" : "");
}

TEST(EdtClusterLayout, RegionsFitAndDoNotOverlap) {
  int checked = 0, pushed = 0;
  for (int nx : {2, 8, 16, 24, 37, 64, 80, 96, 128})
    for (int ny : {1, 5, 8, 40, 80, 97})
      for (int nz : {1, 2, 3, 7, 8, 16, 24, 31, 32, 33, 61})
        for (size_t limit : {size_t(48) * 1024, size_t(101376), size_t(232448)})
          for (int max_cluster : {8, 16})
            for (bool table : {false, true})
              for (int stack : {0, nz}) {
                const GridShape s{nx, ny, nz};
                const ClusterLayout l = cluster_layout(s, limit, max_cluster, stack, table);
                const std::string at = describe(s, limit, max_cluster, stack, table);
                if (l.cluster == 0) continue;  // refused: the kernel is not used there
                ++checked;
                const size_t plane = size_t(nx) * ny, ppb = size_t(l.planes_per_block);
                // every plane has a block, and no block is without one
                ASSERT_LE(l.cluster, max_cluster) << at;
                ASSERT_GE(size_t(l.cluster) * ppb, size_t(nz)) << at;
                ASSERT_LT(size_t(l.cluster - 1) * ppb, size_t(nz)) << at;
                // the shares cover the plane in 16-byte units
                ASSERT_EQ(l.column_share % 8, 0) << at;
                ASSERT_GE(size_t(l.cluster) * size_t(l.column_share), plane) << at;
                // line1 holds the block's planes after pass 1 and its z-columns in pass 3
                ASSERT_GE(l.line1_elems, ppb * plane) << at;
                ASSERT_GE(l.line1_elems, size_t(nz) * size_t(l.column_share)) << at;
                ASSERT_EQ(l.line1_elems % 8, 0u) << at;  // plane2 starts 16-byte aligned
                // plane2 holds the staged bytes and pass 2's planes, then the stacks or floors
                ASSERT_GE(l.plane2_elems, ppb * plane) << at;
                ASSERT_GE(l.plane2_elems, size_t(2) * size_t(stack) * kThreads) << at;
                ASSERT_GE(l.plane2_elems, size_t(2) * size_t(l.column_share)) << at;
                // the distance table after plane2, 4-byte aligned, within the bytes
                size_t used = (l.line1_elems + l.plane2_elems) * 2;
                if (table) {
                  ASSERT_GE(l.table_elems, l.line1_elems + l.plane2_elems) << at;
                  ASSERT_EQ(l.table_elems % 2, 0u) << at;
                  used = l.table_elems * 2 + kDistanceTable * 4;
                } else {
                  ASSERT_EQ(l.table_elems, 0u) << at;
                }
                ASSERT_EQ(l.bytes, used) << at;
                ASSERT_LE(l.bytes, limit) << at;
                // pass 3's table after the floors (2 column_share elements), inside plane2
                const size_t floors_end = size_t(2) * size_t(l.column_share);
                if (l.pass3_table_elems) {
                  ASSERT_GE(l.pass3_table_elems, floors_end) << at;
                  ASSERT_EQ(l.pass3_table_elems % 8, 0u) << at;
                  ASSERT_LE(l.pass3_table_elems + 2 * size_t(kDistanceTable), l.plane2_elems) << at;
                }
                if (l.push_line1_elems == 0) continue;
                ++pushed;
                // The push form, in plane2's space (bytes): the staged occupancy of the block's
                // planes, then the deal's words (one from each block, or the published word the
                // cluster reads while pass 1 writes), the deal's mbarrier, the push mbarrier,
                // pass 1's plane; pass 2's plane at the start. The push mbarrier lives from the
                // start to pass 3, pass 2 overwrites only staged bytes.
                ASSERT_GE(ppb, 2u) << at;
                ASSERT_EQ(plane % 8, 0u) << at;
                ASSERT_LE(nz, 32) << at;
                const size_t word = (ppb * plane + 3) / 4 * 4;
                const Range staged{0, ppb * plane}, published{word, word + 4 * kMaxDealWords};
                const Range barrier{l.push_barrier_bytes, l.push_barrier_bytes + 8};
                const Range deal{l.deal_barrier_bytes, l.deal_barrier_bytes + 8};
                const Range pass1{l.push_line1_elems * 2, (l.push_line1_elems + plane) * 2};
                const Range pass2{0, plane * 2};
                ASSERT_LE(l.cluster, kMaxDealWords) << at;
                ASSERT_EQ(l.deal_barrier_bytes % 8, 0u) << at;
                for (Range r : {staged, published, barrier, pass1})
                  ASSERT_TRUE(disjoint(r, deal)) << at;
                ASSERT_EQ(l.push_barrier_bytes % 8, 0u) << at;
                ASSERT_EQ(l.push_line1_elems % 8, 0u) << at;
                for (Range r : {published, barrier, pass1}) ASSERT_TRUE(disjoint(r, staged)) << at;
                ASSERT_TRUE(disjoint(published, barrier)) << at;
                ASSERT_TRUE(disjoint(published, pass1)) << at;
                ASSERT_TRUE(disjoint(barrier, pass1)) << at;
                ASSERT_TRUE(disjoint(pass2, published)) << at;
                ASSERT_TRUE(disjoint(pass2, barrier)) << at;
                ASSERT_TRUE(disjoint(pass2, pass1)) << at;
                ASSERT_LE(pass1.end, l.plane2_elems * 2) << at;
                // the floors and pass 3's table over pass 1's plane, once pass 2 has read it
                const size_t end =
                    l.push_line1_elems + (l.pass3_table_elems
                                              ? l.pass3_table_elems + 2 * size_t(kDistanceTable)
                                              : round_up8(floors_end));
                ASSERT_LE(end, l.plane2_elems) << at;
                ASSERT_TRUE(disjoint(Range{l.push_line1_elems * 2, end * 2}, barrier)) << at;
              }
  EXPECT_GT(checked, 1000);
  EXPECT_GT(pushed, 50);  // the default's grids among them: the push form is laid out somewhere
  const ClusterLayout d = cluster_layout(GridShape{80, 80, 24}, 232448, 8, 0, false);
  EXPECT_EQ(d.cluster, 8);
  EXPECT_EQ(d.bytes, 76800u);  // 3 blocks an SM with their reserved 1 KB each
  EXPECT_GT(d.push_line1_elems, 0u);
}

}  // namespace
}  // namespace aerobatch::edt_cluster
