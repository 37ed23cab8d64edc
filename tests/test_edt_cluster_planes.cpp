// The cluster EDT's plane bookkeeping (kernels/esdf/cluster_planes.h) against brute force: the
// walk of passes 1 and 2 over the computed planes' units, the division by a cluster's block
// count, the balanced form's deal of a world's computed planes and its lookup of each plane's
// source, and the deal that gives a block its own computed plane first. The kernel runs this
// code on the device; here every case is enumerated on the CPU.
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

// own_planes_first by its rule, spelled out: each block with a computed plane among its own
// takes its lowest; the others, in rank order, take what is left, lowest first.
std::vector<int> own_first_by_rule(uint32_t computed, int blocks, int ppb) {
  std::vector<int> plane(size_t(blocks), -1);
  std::vector<bool> taken(32, false);
  for (int b = 0; b < blocks; ++b)
    for (int z = b * ppb; z < (b + 1) * ppb && z < 32; ++z)
      if (bit(computed, z)) {
        plane[size_t(b)] = z;
        taken[size_t(z)] = true;
        break;
      }
  std::vector<int> left;
  for (int z = 0; z < 32; ++z)
    if (bit(computed, z) && !taken[size_t(z)]) left.push_back(z);
  size_t k = 0;
  for (int b = 0; b < blocks; ++b)
    if (plane[size_t(b)] < 0 && k < left.size()) plane[size_t(b)] = left[k++];
  return plane;
}

// The kernel's two steps (envs/esdf_cluster.cu own_first_plane) with the warp's collectives
// done over the 32 lanes here.
std::vector<int> own_first_by_lanes(uint32_t computed, int blocks, int ppb) {
  uint32_t own[32], taken = 0, without = 0;
  for (int l = 0; l < 32; ++l) {
    own[l] = own_computed(computed, l, blocks, ppb);
    taken |= own[l] & (0u - own[l]);
    if (l < blocks && own[l] == 0) without |= 1u << l;
  }
  std::vector<int> plane(static_cast<size_t>(blocks));
  for (int b = 0; b < blocks; ++b)
    plane[size_t(b)] = own_first_plane_of_lane(computed, own[b], taken, without, b, blocks);
  return plane;
}

TEST(ClusterPlanes, NthSetBitCountsFromTheLowest) {
  std::mt19937 rng(5);
  for (int t = 0; t < 3000; ++t) {
    const uint32_t m = t == 0 ? 0u : (t == 1 ? ~0u : uint32_t(rng()) & uint32_t(rng()));
    std::vector<int> set;
    for (int z = 0; z < 32; ++z)
      if (bit(m, z)) set.push_back(z);
    for (int n = 0; n <= 32; ++n)
      ASSERT_EQ(nth_set_bit32(m, n), n < int(set.size()) ? set[size_t(n)] : -1) << m << " " << n;
  }
}

// Every grid the push form takes (nz <= 32, up to 16 blocks): every computed plane to exactly one
// block, none to a block twice, each block with computed planes of its own computing its lowest;
// all masks of a world's computed planes (plane 0 always) with no more planes than blocks, where
// nz <= 17, and 20,000 drawn ones beyond.
TEST(ClusterPlanes, OwnPlanesFirstDealEachComputedPlaneToOneBlock) {
  std::mt19937 rng(7);
  int64_t cases = 0;
  for (int max_cluster : {8, 16})
    for (int nz = 1; nz <= 32; ++nz) {
      const int ppb = (nz + max_cluster - 1) / max_cluster, blocks = (nz + ppb - 1) / ppb;
      const auto check = [&](uint32_t computed) {
        if (popc32(computed) > blocks) return;
        ++cases;
        const std::vector<int> got = own_first_by_lanes(computed, blocks, ppb);
        ASSERT_EQ(got, own_first_by_rule(computed, blocks, ppb))
            << "nz " << nz << " blocks " << blocks << " computed " << computed;
        uint32_t dealt = 0;
        for (int b = 0; b < blocks; ++b) {
          const int z = got[size_t(b)];
          if (z < 0) continue;
          ASSERT_TRUE(bit(computed, z)) << "nz " << nz << " computed " << computed;
          ASSERT_FALSE(bit(dealt, z)) << "plane " << z << " dealt twice, computed " << computed;
          dealt |= 1u << z;
        }
        ASSERT_EQ(dealt, computed) << "nz " << nz << " computed " << computed;
      };
      const uint32_t all = bits_below(nz);
      if (nz <= 17) {
        for (uint32_t rest = 0; rest <= (all >> 1); ++rest) check(1u | (rest << 1));
      } else {
        for (int t = 0; t < 20000; ++t) {
          uint32_t m = 1u;  // a few planes, as forests have
          const int n = 1 + int(rng() % uint32_t(blocks));
          for (int k = 1; k < n; ++k) m |= 1u << (rng() % uint32_t(nz));
          check(m & all);
        }
      }
    }
  EXPECT_GT(cases, 500000);
}

}  // namespace
}  // namespace aerobatch
