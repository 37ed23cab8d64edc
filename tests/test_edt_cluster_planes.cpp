// The cluster EDT's plane bookkeeping (kernels/esdf/cluster_planes.h) against brute force: the
// walk of passes 1 and 2 over the computed planes' units, the division by a cluster's block
// count, and the balanced form's deal of a world's computed planes and its lookup of each plane's
// source. The kernel runs this code on the device; here every case is enumerated on the CPU.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include "kernels/esdf/cluster_planes.h"

namespace aerobatch {
namespace {

using namespace cluster_planes;

bool bit(uint32_t m, int i) { return i < 32 && ((m >> i) & 1u) != 0; }

TEST(ClusterPlanes, SmallDivisorEqualsIntegerDivision) {
  for (int d = 1; d <= 16; ++d) {
    const SmallDivisor by(d);
    for (int k = 0; k < 32; ++k) ASSERT_EQ(by.quotient(k), k / d) << k << " / " << d;
  }
}

TEST(ClusterPlanes, ClearAtOrBelowIsTheHighestClearBit) {
  std::mt19937 rng(3);
  for (int t = 0; t < 2000; ++t) {
    const uint32_t m = t < 2 ? (t == 0 ? 0u : ~0u) : uint32_t(rng()) | (t % 3 ? 0u : 0xFFFF0000u);
    for (int p = 0; p < 32; ++p) {
      int want = -1;
      for (int q = p; q >= 0; --q)
        if (!bit(m, q)) {
          want = q;
          break;
        }
      ASSERT_EQ(clear_at_or_below(m, p), want) << std::hex << m << std::dec << " p " << p;
    }
  }
}

// Every unit (plane, a, b) of the planes not repeated, each exactly once, warp w taking the units
// w, w + step, ... of those planes laid end to end, plane after plane in order.
TEST(ClusterPlanes, ComputedUnitsDealTheComputedPlanesUnitsInTurn) {
  std::mt19937 rng(5);
  const int step = 12;  // the kernel's warps a block
  for (int t = 0; t < 3000; ++t) {
    const int planes = 1 + int(rng() % (t % 5 == 0 ? 40u : 32u));
    uint32_t repeats = 0;
    if (planes <= 32 && t % 4 != 0) {  // bit 0 too: the copies across blocks set it
      repeats = uint32_t(rng()) & bits_below(planes);
      if (t % 7 == 0) repeats = bits_below(planes);  // every plane repeated
    }
    const int na = 1 + int(rng() % 20), nb = 1 + int(rng() % (t % 2 ? 1u : 12u));
    std::vector<std::tuple<int, int, int>> units;  // (plane, a, b), a fastest
    for (int p = 0; p < planes; ++p) {
      if (bit(repeats, p)) continue;
      for (int b = 0; b < nb; ++b)
        for (int a = 0; a < na; ++a) units.emplace_back(p, a, b);
    }
    for (int w = 0; w < step; ++w) {
      std::vector<std::tuple<int, int, int>> got;
      for (ComputedUnits at(repeats, w, na, nb); at.plane < planes;
           at.advance(repeats, step, na, nb)) {
        got.emplace_back(at.plane, at.a, at.b);
        ASSERT_LE(got.size(), units.size()) << "walk does not end";
      }
      std::vector<std::tuple<int, int, int>> want;
      for (size_t i = size_t(w); i < units.size(); i += size_t(step)) want.push_back(units[i]);
      ASSERT_EQ(got, want) << "planes " << planes << " repeats " << std::hex << repeats << std::dec
                           << " na " << na << " nb " << nb << " warp " << w;
    }
  }
}

// The deal of every mask of computed planes a world of nz <= 32 planes can have (plane 0 always
// computed), over the cluster sizes the kernel's layout gives: each computed plane goes to one
// block and slot, the blocks' counts differ by one at most and fit their planes_per_block slots,
// and plane z reads the values of the highest computed plane at or below it.
TEST(ClusterPlanes, BalancedPlanesDealEachComputedPlaneOnceAndFindEverySource) {
  std::mt19937 rng(7);
  for (int t = 0; t < 4000; ++t) {
    const int nz = 1 + int(rng() % 32);
    const int max_cluster = t % 3 == 0 ? 16 : 8;
    const int ppb = (nz + max_cluster - 1) / max_cluster;  // as cluster_layout deals them
    const int blocks = (nz + ppb - 1) / ppb;
    uint32_t computed = (uint32_t(rng()) & bits_below(nz)) | 1u;
    if (t % 11 == 0) computed = 1u;              // one plane repeated all the way up
    if (t % 13 == 0) computed = bits_below(nz);  // none repeated
    const BalancedPlanes deal(computed, blocks);
    std::set<int> dealt;
    int lo = 1 << 30, hi = -1, total = 0;
    for (int rank = 0; rank < blocks; ++rank) {
      const int n = deal.count(rank);
      lo = std::min(lo, n), hi = std::max(hi, n), total += n;
      ASSERT_LE(n, ppb) << "nz " << nz << " rank " << rank;
      for (int slot = 0; slot < n; ++slot) {
        const int p = deal.plane(rank, slot);
        ASSERT_TRUE(bit(computed, p)) << p;
        ASSERT_TRUE(dealt.insert(p).second) << "plane " << p << " dealt twice";
        // the lookup from the ordinal finds this block and slot again
        const int k = deal.ordinal(p);
        ASSERT_EQ(deal.owner(k), rank);
        ASSERT_EQ(deal.slot(k), slot);
      }
    }
    ASSERT_EQ(total, __builtin_popcount(computed));
    ASSERT_EQ(int(dealt.size()), total);
    ASSERT_LE(hi - lo, 1);
    for (int z = 0; z < nz; ++z) {
      int source = z;
      while (!bit(computed, source)) --source;
      const int k = deal.ordinal(z);
      ASSERT_EQ(deal.plane(deal.owner(k), deal.slot(k)), source) << "z " << z;
    }
  }
}

}  // namespace
}  // namespace aerobatch
