// The cluster EDT's shared memory per block (envs/esdf_cluster.cu): where each pass's planes,
// the gathered or pushed z-columns, the floors, the tables and the push form's mbarrier lie, for a
// grid, a shared-memory limit and a cluster bound. Host code (the kernel receives the layout by
// value), so that tests/test_edt_cluster_layout.cpp holds its regions to the kernel's needs on the
// CPU: what must not overlap does not, and everything fits.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/esdf/grid.h"

namespace aerobatch::edt_cluster {

constexpr int kThreads = 384;    // a block's threads
constexpr int kMaxRowWords = 4;  // rows of up to 128 voxels as a 128-bit mask
constexpr int32_t kMaxNoSeed = 0x7FFF;
constexpr int kDistanceTable = 1024;  // squared distances whose metres a table holds
constexpr int kMaxDealWords = 16;     // the balanced deal's words: a block's planes' repeat bits

struct ClusterLayout {
  int cluster = 0;  // blocks per world
  int planes_per_block = 0;
  int column_share = 0;      // in-plane positions whose z-columns a block owns in pass 3
  size_t line1_elems = 0;    // line1 after pass 1, then the block's z-columns in pass 3
  size_t table_elems = 0;    // where the distance table starts, in uint16 elements (0: no table)
  size_t bytes = 0;          // dynamic shared memory per block
  bool pair_stores = false;  // the ESDF is aligned for pass 3's packs: one store of a pack's floats
  // where pass 3's distance table (ClusterVariant::pass3_table) starts in plane2's space, after
  // the floors, in uint16 elements (0: none)
  size_t pass3_table_elems = 0;
  // ClusterVariant::push_columns (0: not on this grid): where pass 1 writes in plane2's space (in
  // uint16 elements, after the mbarriers) and where the block's mbarrier lies (in bytes, past the
  // balanced deal's words and its mbarrier); pass 2 writes plane2's first plane, and the columns
  // the cluster pushes land in line1's space, which nothing else then uses
  size_t push_line1_elems = 0, push_barrier_bytes = 0;
  // ClusterVariant::deal_by_stores, on the same grids (bytes in plane2's space, 0: none): the
  // mbarrier that counts the kMaxDealWords words the cluster's blocks store to this one, which lie
  // past the staged bytes (word r from block r)
  size_t deal_barrier_bytes = 0;
  size_t plane2_elems = 0;  // plane2's space, in uint16 elements
};

AB_HD_INLINE size_t round_up8(size_t n) { return (n + 7) / 8 * 8; }

// stack_words: 32-bit words of envelope stack per thread that plane2's space must hold (0: none).
// table: room for the kDistanceTable floats of ClusterVariant::distance_table after plane2.
inline ClusterLayout cluster_layout(GridShape s, size_t smem_limit, int max_cluster,
                                    int stack_words, bool table) {
  ClusterLayout l;
  if (s.nx > 32 * kMaxRowWords || s.no_seed_squared() > kMaxNoSeed) return l;
  const int ppb = (s.nz + max_cluster - 1) / max_cluster;
  const size_t plane = size_t(s.nx) * s.ny;
  l.planes_per_block = ppb;
  l.cluster = (s.nz + ppb - 1) / ppb;  // no block without a plane
  // shares of 8 positions (16 bytes) so that whole shares copy as 16-byte vectors
  l.column_share = int(round_up8((plane + l.cluster - 1) / l.cluster));
  l.line1_elems = round_up8(std::max(ppb * plane, size_t(s.nz) * l.column_share));
  // plane2's space, once the cluster has copied it, also holds the stacks or the pair form's
  // column floors (a word per class and pair of columns)
  const size_t plane2_elems = std::max(
      {ppb * plane, size_t(2) * stack_words * kThreads, size_t(2) * size_t(l.column_share)});
  l.plane2_elems = plane2_elems;
  l.bytes = (l.line1_elems + plane2_elems) * sizeof(uint16_t);
  if (table) {
    l.table_elems = l.line1_elems + round_up8(plane2_elems);
    l.bytes = l.table_elems * sizeof(uint16_t) + kDistanceTable * sizeof(float);
  }
  if (l.bytes > smem_limit) return ClusterLayout{};
  const size_t after_floors = round_up8(size_t(2) * size_t(l.column_share));
  if (plane2_elems >= after_floors + 2 * kDistanceTable) l.pass3_table_elems = after_floors;
  // the push form: one computed plane a block (2 plane-sized areas in plane2's space besides the
  // staged bytes' word), 16-byte shares, and the floors and pass 3's table after pass 1's plane
  const size_t published = (ppb * plane + 3) / 4 * 4;  // bytes, as the kernel places it
  const size_t deal_barrier = (published + 4 * kMaxDealWords + 7) / 8 * 8;
  const size_t barrier = deal_barrier + 8;
  const size_t start = round_up8((barrier + 8) / 2);
  const size_t floors_end =
      l.pass3_table_elems ? l.pass3_table_elems + 2 * size_t(kDistanceTable) : after_floors;
  if (ppb >= 2 && plane % 8 == 0 && s.nz <= 32 && 2 * plane <= published &&
      start + std::max(plane, floors_end) <= plane2_elems) {
    l.push_line1_elems = start;
    l.push_barrier_bytes = barrier;
    l.deal_barrier_bytes = deal_barrier;
  }
  return l;
}

}  // namespace aerobatch::edt_cluster
