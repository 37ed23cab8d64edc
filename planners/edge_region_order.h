// A batch's edges reordered by world, then by the region of the grid (a cube of region_voxels on
// a side) that holds each edge's first endpoint: the order the refilling lanes take them in
// where EdgeCheckParams::lane_region_voxels is set. A block of lanes that walks its own share of
// that order (planners/edge_check_lanes.cu) reads one small part of one world at a time, which
// its SM's L1 holds, where the batch's own order has every SM sampling whole worlds at random
// (bench/RESULTS.md, session 27). Internal to planners/ (and bench_plan, which times it).
#pragma once

#include <cstdint>

#include "host/buffer.h"
#include "kernels/core/vec3.h"
#include "kernels/esdf/grid.h"
#include "planners/edge_check.h"

namespace aerobatch::detail {

// The reordered copy on the CUDA device: edge k of the copy is edge index[k] of the batch. A
// counting sort (within a region the edges come in no fixed order: atomics; no result depends on
// it). Edges whose env is out of range go last, as they are.
struct RegionOrderedEdges {
  Buffer<Vec3> a, b;
  Buffer<int32_t> env, index;
  EdgeBatchView view() const { return {a.data(), b.data(), env.data(), a.size()}; }
};

// Throws InputError("lane_region_voxels", ...) where the batch's regions would number more than
// 2^28, or where the batch holds 2^31 edges or more.
RegionOrderedEdges order_edges_by_region_cuda(const EsdfBatchView& worlds,
                                              const EdgeBatchView& edges, int32_t region_voxels);

}  // namespace aerobatch::detail
