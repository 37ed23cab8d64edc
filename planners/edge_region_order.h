// The order in which the refilling lanes take a batch's edges when EdgeCheckParams::
// lane_region_voxels is set: by world, then by the region of the grid (region_voxels along x
// and y, the grid's whole height) that holds the edge's first endpoint. A block of lanes that
// takes its edges in that order (planners/edge_check_lanes.cu, each block on its own share)
// reads one part of one world at a time, which its SM's L1 can hold, instead of random points of
// several worlds (bench/RESULTS.md, session 27). Internal to planners/.
#pragma once

#include <cstdint>

#include "host/buffer.h"
#include "kernels/esdf/grid.h"
#include "planners/edge_check.h"

namespace aerobatch::detail {

// The edges' positions in that order, on the CUDA device: order[k] is the k-th edge to take.
// A counting sort; within a region the edges come in no fixed order (atomics), which changes
// no result (each edge's result depends on the edge alone). An edge whose env is out of range
// goes last. Throws InputError("lane_region_voxels", ...) where the regions of the batch would
// number more than 2^26.
Buffer<int32_t> edge_region_order_cuda(const EsdfBatchView& worlds, const EdgeBatchView& edges,
                                       int32_t region_voxels);

}  // namespace aerobatch::detail
