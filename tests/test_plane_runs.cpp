// The plane-runs EDT's bookkeeping (kernels/esdf/plane_runs.h) against brute force on the CPU:
// bytes to bits, a row's bits read across word boundaries, the slot of each plane, which grids
// the kernel takes and where its shared memory lies. The kernel runs this code on the device;
// its fields are checked against the CPU's portable passes on a GPU (GpuEquivalence).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "kernels/esdf/plane_runs.h"

namespace aerobatch {
namespace {

using namespace plane_runs;

TEST(PlaneRuns, NonzeroBitsMarkEveryNonzeroByte) {
  std::mt19937 rng(7);
  const uint8_t values[] = {0, 1, 2, 0x80, 0xFF, 0x10, 0x7F};
  for (int t = 0; t < 20000; ++t) {
    uint8_t bytes[16];
    for (uint8_t& b : bytes) b = t < 7 ? values[t] : values[rng() % 7];
    uint32_t w[4] = {0, 0, 0, 0};
    uint32_t want = 0;
    for (int k = 0; k < 16; ++k) {
      w[k / 4] |= uint32_t(bytes[k]) << (8 * (k % 4));
      if (bytes[k] != 0) want |= 1u << k;
    }
    ASSERT_EQ(nonzero_bits16(w[0], w[1], w[2], w[3]), want) << t;
  }
  for (uint32_t b = 0; b < 256; ++b)  // each byte value in each position
    for (int k = 0; k < 4; ++k)
      ASSERT_EQ(nonzero_bits4(b << (8 * k)), b != 0 ? 1u << k : 0u) << b << " at " << k;
}

TEST(PlaneRuns, BitsFromReadsAcrossWords) {
  std::mt19937 rng(11);
  std::vector<uint32_t> words(9);
  for (uint32_t& w : words) w = uint32_t(rng());
  const auto bit = [&](int v) { return (words[v / 32] >> (v % 32)) & 1u; };
  for (int first = 0; first + 32 <= 32 * 8; ++first) {
    uint32_t want = 0;
    for (int k = 0; k < 32; ++k) want |= bit(first + k) << k;
    ASSERT_EQ(bits_from(words.data(), first), want) << first;
  }
}

TEST(PlaneRuns, SlotIsTheComputedPlanesAtOrBelow) {
  std::mt19937 rng(5);
  for (int t = 0; t < 3000; ++t) {
    const uint32_t computed = (t == 0 ? 0u : t == 1 ? ~0u : uint32_t(rng())) | 1u;
    int slot = -1;
    for (int z = 0; z < 32; ++z) {
      if ((computed >> z) & 1u) ++slot;
      ASSERT_EQ(slot_of(computed, z), slot) << computed << " z " << z;
      // the plane a slot stands for: the computed plane at or below z
      int from = z;
      while (((computed >> from) & 1u) == 0) --from;
      ASSERT_EQ(nth_set_bit32(computed, slot), from);
    }
  }
}

// row_pass<kWords> on rows of every length up to 32 kWords, at densities from empty to full,
// against the nearest other-class voxel found by scanning the whole row.
template <int kWords>
void expect_row_pass_exact(std::mt19937& rng) {
  for (int nx = 1; nx <= 32 * kWords; ++nx)
    for (double density : {0.0, 0.02, 0.3, 0.5, 0.9, 1.0}) {
      std::bernoulli_distribution occupied(density);
      std::vector<bool> row(static_cast<size_t>(nx), false);
      uint32_t occ[kWords] = {};
      for (int x = 0; x < nx; ++x)
        if ((row[size_t(x)] = occupied(rng))) occ[x / 32] |= 1u << (x % 32);
      const int32_t no_seed = 100000;
      int next = 0;
      row_pass<kWords>(occ, nx, no_seed, [&](int32_t x, int32_t d2, bool mine) {
        ASSERT_EQ(x, next++);
        ASSERT_EQ(mine, bool(row[size_t(x)]));
        int32_t want = no_seed;
        for (int p = 0; p < nx; ++p)
          if (row[size_t(p)] != row[size_t(x)]) want = std::min(want, (p - x) * (p - x));
        ASSERT_EQ(d2, want) << "nx " << nx << " x " << x << " density " << density;
      });
      ASSERT_EQ(next, nx);
    }
}

TEST(PlaneRuns, RowPassFindsTheNearestOtherClassVoxel) {
  std::mt19937 rng(13);
  expect_row_pass_exact<1>(rng);
  expect_row_pass_exact<2>(rng);
  expect_row_pass_exact<3>(rng);
  expect_row_pass_exact<4>(rng);
}

TEST(PlaneRuns, GridsTheKernelTakes) {
  EXPECT_TRUE(runs_grid_accepted(GridShape{80, 80, 24}));
  EXPECT_TRUE(runs_grid_accepted(GridShape{64, 48, 22}));
  EXPECT_TRUE(runs_grid_accepted(GridShape{4, 4, 1}));
  EXPECT_FALSE(runs_grid_accepted(GridShape{38, 20, 61}));  // nz past the mask, nx not quads
  EXPECT_FALSE(runs_grid_accepted(GridShape{36, 5, 16}));   // a plane not whole 16-byte words
  EXPECT_FALSE(runs_grid_accepted(GridShape{80, 80, 33}));  // more planes than the mask holds
  EXPECT_FALSE(runs_grid_accepted(GridShape{132, 4, 4}));   // a row past four words
  EXPECT_FALSE(runs_grid_accepted(GridShape{84, 96, 1}));   // pass 2 past its tiles (72 > 64)
  EXPECT_TRUE(runs_grid_accepted(GridShape{80, 96, 1}));    // 60 tiles
  EXPECT_FALSE(runs_grid_accepted(GridShape{96, 96, 24}));  // squared distances past int16
  EXPECT_FALSE(runs_grid_accepted(GridShape{0, 4, 4}));
}

TEST(PlaneRuns, LayoutRegionsFitAndDoNotOverlap) {
  // the H100's 228 KiB an SM, 1 KiB kept a block: two blocks an SM at 80 x 80 x 24 hold 7 slots
  const size_t two_an_sm = 233472 / 2 - 1024;
  const RunsLayout l = runs_layout(GridShape{80, 80, 24}, two_an_sm, 0);
  EXPECT_EQ(l.slots, 7);
  EXPECT_EQ(runs_layout(GridShape{80, 80, 24}, two_an_sm, 3).slots, 3);
  EXPECT_EQ(runs_layout(GridShape{80, 80, 24}, 1000, 0).slots, 0);
  EXPECT_EQ(runs_layout(GridShape{38, 20, 61}, two_an_sm, 0).slots, 0);
  for (GridShape s : {GridShape{80, 80, 24}, GridShape{64, 48, 22}, GridShape{4, 4, 1},
                      GridShape{16, 1, 32}, GridShape{112, 32, 9}}) {
    for (size_t budget : {two_an_sm, size_t(232448), size_t(40000)}) {
      const RunsLayout r = runs_layout(s, budget, 0);
      if (r.slots == 0) continue;
      const size_t plane = size_t(s.nx) * s.ny;
      EXPECT_LE(r.slots, s.nz);
      EXPECT_LE(r.bytes, budget);
      EXPECT_EQ(r.bits_offset, size_t(r.slots) * plane * 2);  // the slots, then the bits
      EXPECT_EQ(r.bits_offset % 16, 0u);                      // the slots' quads aligned
      EXPECT_GE(size_t(r.bit_words) * 32, plane + 32);        // a word past the last bit
      EXPECT_GE(r.slot_offsets - r.bits_offset, size_t(s.nz) * r.bit_words * 4);
      EXPECT_GE(r.slot_offsets - r.bits_offset, size_t(1024) * 4);      // the table after them
      EXPECT_GE(r.bytes - r.slot_offsets, size_t(kMaxPlanes + 1) * 4);  // offsets and the mask
      // one more slot would not fit (or the world has no more planes)
      if (r.slots < s.nz) {
        EXPECT_GT(r.bytes + plane * 2, budget);
      }
    }
  }
}

}  // namespace
}  // namespace aerobatch
