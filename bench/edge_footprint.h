// What the batched edge checker asks of memory, counted on the CPU: the edges replayed through
// check_edges' own per-edge body (planners/edge_check_body.h) with loads that note each address
// (bench/recording_load.h).
// Per edge, the bytes requested and the distinct 32-byte sectors it touches (its traffic past L1
// when no other edge left them there), and the sectors and lines the same corners would touch in
// the field's bricks; per world, the distinct sectors all its edges touch (the DRAM traffic when
// L2 holds the world while its edges run).
#pragma once

#include <cstdint>
#include <vector>

#include "kernels/core/vec3.h"
#include "kernels/esdf/grid.h"
#include "planners/edge_check.h"

namespace aerobatch::bench {

struct EdgeFootprint {
  int64_t edges = 0, worlds = 0;                             // worlds: those with at least one edge
  double float_bytes_per_edge = 0, code_bytes_per_edge = 0;  // requested
  double sectors_per_edge = 0;                               // distinct, an edge alone
  double lines_per_edge = 0;                                 // distinct 128 B lines of the field
  // the same corners in the field's bricks (kernels/trace/esdf_brick_field.h): distinct sectors
  // and lines an edge alone
  double brick_sectors_per_edge = 0, brick_lines_per_edge = 0;
  double sectors_per_world = 0;  // distinct, a world's edges together
};

// worlds (and params.bound) in CPU memory; edge i in world env[i]. The same march as check_edges
// with `params` (exact through the cell memo, plain, or bounded).
EdgeFootprint edge_footprint(const EsdfBatchView& worlds, const std::vector<Vec3>& a,
                             const std::vector<Vec3>& b, const std::vector<int32_t>& env,
                             const EdgeCheckParams& params);

}  // namespace aerobatch::bench
