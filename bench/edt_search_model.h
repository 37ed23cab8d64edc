// What the cluster EDT's searches and plane copies do, counted on the CPU (envs/esdf_cluster.cu):
// the z-planes that repeat the plane below them (within the kernel's blocks, and at all), and the
// search steps of pass 2 on quads and of pass 3 on pairs a warp takes, its longest lane's as the
// warp waits for it, with and without floors (kernels/esdf/edt_pair_search.h). The searches are
// the kernel's own functions run on the host over a line that counts its reads, on warps formed
// as the kernel forms them; their inputs, each plane's 1-D and 2-D transforms, are brute force.
#pragma once

#include <cstdint>

#include "kernels/esdf/grid.h"

namespace aerobatch::bench {

struct EdtSearchModel {
  int planes_per_block = 0;              // the kernel's layout at 8 blocks a world
  double planes_repeated_in_blocks = 0;  // fraction of all planes the kernel copies in a block
  double planes_repeated = 0;            // fraction equal to the plane below (across blocks too)
  // search steps of the warp's longest lane, per warp; -1 where the shape admits no such form
  double pass2_quads_steps = -1, pass2_quads_steps_floored = -1;  // warps of 4 quads x 8 rows
  double pass3_pairs_steps = -1, pass3_pairs_steps_floored = -1;  // warps of 32 pairs of columns
};

// occupancy: (n_worlds, nz, ny, nx) on the host, nonzero = occupied.
EdtSearchModel edt_search_model(const uint8_t* occupancy, int64_t n_worlds, GridShape s);

}  // namespace aerobatch::bench
