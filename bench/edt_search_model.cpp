#include "bench/edt_search_model.h"

#include <algorithm>
#include <cstring>
#include <vector>

#include "kernels/esdf/edt_pair_search.h"

namespace aerobatch::bench {

namespace {

constexpr int kMaxCluster = 8, kThreadsPerWarp = 32;
constexpr int kQuadTileX = 4, kQuadTileRows = 8;  // envs/esdf_cluster.cu: pass 2's quad tiles

// A line of packed words that counts how many the search reads.
template <int kWords>
struct CountedLine {
  const std::vector<PackedWords<kWords>>* words;
  int* reads;
  PackedWords<kWords> operator()(int q) const {
    ++*reads;
    return (*words)[size_t(q)];
  }
};

// steps of one search: its own entry, then two probes a step
template <int kWords>
int search_steps(const std::vector<PackedWords<kWords>>& line, int u, bool floored) {
  int reads = 0;
  const CountedLine<kWords> counted{&line, &reads};
  if (floored) {
    const PackedFloors<kWords> f =
        packed_line_floors<kWords>([&](int q) { return line[size_t(q)]; }, int(line.size()), 1);
    packed_line_search<kWords>(counted, u, int(line.size()), 1, f);
  } else {
    packed_line_search<kWords>(counted, u, int(line.size()), 1);
  }
  return (reads - 1) / 2;
}

// squared distance to the nearest other-class voxel of the row (pass 1) and of the plane (pass
// 2), brute force; no_seed where there is none
void plane_transforms(const uint8_t* occ, GridShape s, std::vector<int32_t>& row,
                      std::vector<int32_t>& plane) {
  const int32_t no_seed = s.no_seed_squared();
  for (int y = 0; y < s.ny; ++y)
    for (int x = 0; x < s.nx; ++x) {
      const bool mine = occ[y * s.nx + x] != 0;
      int32_t best = no_seed;
      for (int xx = 0; xx < s.nx; ++xx)
        if ((occ[y * s.nx + xx] != 0) != mine) best = std::min(best, (xx - x) * (xx - x));
      row[size_t(y * s.nx + x)] = best;
    }
  for (int y = 0; y < s.ny; ++y)
    for (int x = 0; x < s.nx; ++x) {
      const bool mine = occ[y * s.nx + x] != 0;
      int32_t best = row[size_t(y * s.nx + x)];
      for (int yy = 0; yy < s.ny; ++yy) {
        const bool same = (occ[yy * s.nx + x] != 0) == mine;
        const int32_t f = same ? row[size_t(yy * s.nx + x)] : 0;
        best = std::min(best, f + (yy - y) * (yy - y));
      }
      plane[size_t(y * s.nx + x)] = std::min(best, no_seed);
    }
}

uint32_t pair_word(uint16_t lo, uint16_t hi) { return uint32_t(lo) | (uint32_t(hi) << 16); }

}  // namespace

EdtSearchModel edt_search_model(const uint8_t* occupancy, int64_t n_worlds, GridShape s) {
  EdtSearchModel m;
  const int plane = s.nx * s.ny;
  const int ppb = (s.nz + kMaxCluster - 1) / kMaxCluster;
  const int cluster = (s.nz + ppb - 1) / ppb;
  const int share = (((plane + cluster - 1) / cluster) + 7) / 8 * 8;
  m.planes_per_block = ppb;
  const bool pairs = s.nx % 2 == 0 && s.no_seed_squared() <= kPairMaxNoSeed;
  const bool quads = s.nx % 4 == 0 && pairs;
  int64_t repeated_in_blocks = 0, repeated = 0, p2_warps = 0, p3_warps = 0;
  double p2 = 0, p2f = 0, p3 = 0, p3f = 0;
  std::vector<int32_t> row(static_cast<size_t>(plane)), flat(static_cast<size_t>(plane));
  for (int64_t w = 0; w < n_worlds; ++w) {
    const uint8_t* world = occupancy + w * s.voxels();
    std::vector<uint16_t> plane2(
        static_cast<size_t>(s.voxels()));  // class bit 15 | value, as the kernel's
    for (int z = 0; z < s.nz; ++z) {
      const uint8_t* occ = world + int64_t(z) * plane;
      if (z > 0 && std::memcmp(occ, occ - plane, size_t(plane)) == 0) {
        ++repeated;
        if (z % ppb != 0) ++repeated_in_blocks;
      }
      plane_transforms(occ, s, row, flat);
      for (int i = 0; i < plane; ++i)
        plane2[size_t(z) * plane + i] =
            uint16_t((occ[i] ? 0x8000u : 0u) | uint32_t(flat[size_t(i)]));
      if (!quads) continue;
      // pass 2: a warp per tile of 4 quads x 8 rows, each lane's y-line of 4 x-neighbours
      const int packs = s.nx / 4, tiles_x = (packs + kQuadTileX - 1) / kQuadTileX;
      std::vector<PackedWords<2>> line(static_cast<size_t>(s.ny));
      for (int ty = 0; ty < s.ny; ty += kQuadTileRows)
        for (int tx = 0; tx < tiles_x; ++tx) {
          int longest = 0, longest_floored = 0;
          for (int lane = 0; lane < kThreadsPerWarp; ++lane) {
            const int px = tx * kQuadTileX + lane % kQuadTileX, y = ty + lane / kQuadTileX;
            if (px >= packs || y >= s.ny) continue;
            for (int yy = 0; yy < s.ny; ++yy) {
              uint16_t e[4];
              for (int k = 0; k < 4; ++k) {
                const int i = yy * s.nx + 4 * px + k;
                e[k] = EdtPair16::encode(row[size_t(i)], occ[i] != 0);
              }
              line[size_t(yy)] = PackedWords<2>{{pair_word(e[0], e[1]), pair_word(e[2], e[3])}};
            }
            longest = std::max(longest, search_steps<2>(line, y, false));
            longest_floored = std::max(longest_floored, search_steps<2>(line, y, true));
          }
          p2 += longest;
          p2f += longest_floored;
          ++p2_warps;
        }
    }
    if (!pairs) continue;
    // pass 3: each block's share of the plane's positions, a thread per (z, pair of columns),
    // consecutive pairs of one z in a warp (the kernel's BoxWalk)
    std::vector<PackedWords<1>> column(static_cast<size_t>(s.nz));
    for (int rank = 0; rank < cluster; ++rank) {
      const int c0 = rank * share, nc_pairs = std::max(0, std::min(share, plane - c0)) / 2;
      for (int v0 = 0; v0 < s.nz * nc_pairs; v0 += kThreadsPerWarp) {
        int longest = 0, longest_floored = 0;
        for (int v = v0; v < std::min(v0 + kThreadsPerWarp, s.nz * nc_pairs); ++v) {
          const int x = v % nc_pairs, z = v / nc_pairs;
          for (int zz = 0; zz < s.nz; ++zz) {
            const size_t i = size_t(zz) * plane + size_t(c0 + 2 * x);
            column[size_t(zz)] =
                PackedWords<1>{{EdtPair16::from_class_bit(pair_word(plane2[i], plane2[i + 1]))}};
          }
          longest = std::max(longest, search_steps<1>(column, z, false));
          longest_floored = std::max(longest_floored, search_steps<1>(column, z, true));
        }
        p3 += longest;
        p3f += longest_floored;
        ++p3_warps;
      }
    }
  }
  const double planes = double(n_worlds) * s.nz;
  m.planes_repeated_in_blocks = planes > 0 ? double(repeated_in_blocks) / planes : 0;
  m.planes_repeated = planes > 0 ? double(repeated) / planes : 0;
  if (p2_warps > 0) m.pass2_quads_steps = p2 / double(p2_warps);
  if (p2_warps > 0) m.pass2_quads_steps_floored = p2f / double(p2_warps);
  if (p3_warps > 0) m.pass3_pairs_steps = p3 / double(p3_warps);
  if (p3_warps > 0) m.pass3_pairs_steps_floored = p3f / double(p3_warps);
  return m;
}

}  // namespace aerobatch::bench
