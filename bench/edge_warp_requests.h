// What the edge checker's loads ask of the L1, warp by warp, counted on the CPU, in two orders of
// the same edges: as given, and sorted within each world by where they start. Each edge's trace
// is replayed through check_edge with a field that notes the cell of every sample; warps of 32
// consecutive edges then step in lockstep (a thread per edge, each lane's memo emptied at its
// edge's start), and each of a sample's eight corner loads is one request of the lanes whose
// cell changed, served in as many 128-byte lines (and 32-byte sectors) as their addresses touch.
// It asks whether ordering a world's edges in space, so that a warp's lanes read neighbouring
// cells, would let them share lines: the refilling lanes' schedule is not modelled.
#pragma once

#include <cstdint>
#include <vector>

#include "kernels/core/vec3.h"
#include "kernels/esdf/grid.h"
#include "planners/edge_check.h"

namespace aerobatch::bench {

struct EdgeWarpRequests {
  int64_t edges = 0;
  double requests_per_edge = 0;  // load instructions with a lane loading, per edge
  double lines_per_edge = 0;     // distinct 128 B lines over those requests, per edge
  double sectors_per_edge = 0;   // distinct 32 B sectors, per edge
};

struct EdgeOrderRequests {
  EdgeWarpRequests given;   // the edges' own order
  EdgeWarpRequests sorted;  // within each world, by the Morton code of the start's cell
};

// worlds in CPU memory; edge i in world env[i]; the exact march at params' clearance and steps
EdgeOrderRequests edge_warp_requests(const EsdfBatchView& worlds, const std::vector<Vec3>& a,
                                     const std::vector<Vec3>& b, const std::vector<int32_t>& env,
                                     const EdgeCheckParams& params);

}  // namespace aerobatch::bench
