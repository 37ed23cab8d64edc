// The batched edge checker's rounds of probes (EdgeCheckParams::probe_points,
// planners/edge_probe.h) on the CUDA lanes that refill (planners/edge_lanes.cuh): each lane
// advances its edge params.lane_steps rounds at a time, each round's P samples loaded together. The
// same results as the one-thread-per-edge body on either backend, bit for bit
// (tests/test_plan_edges.cpp).
#include "planners/edge_check_body.h"
#include "planners/edge_lanes.cuh"

namespace aerobatch::detail {

void check_edges_probe_cuda(const EsdfBatchView& worlds, const EdgeBatchView& edges,
                            const EdgeResultView& out, const EdgeCheckParams& params) {
  EdgeLaneLaunch l;
  l.steps = params.lane_steps;
  l.resident_blocks = params.lane_resident_blocks;
  l.partitioned = params.lane_partition;
  l.region_voxels = params.lane_region_voxels;
  with_grid_form(worlds, [&](auto form) {
    using Form = decltype(form);
    if (params.probe_points == 2)
      run_edge_lanes<4>(edge_probe_body<2, Form>(worlds, edges, out, params), edges.count, l);
    else if (params.probe_points == 3)
      run_edge_lanes<4>(edge_probe_body<3, Form>(worlds, edges, out, params), edges.count, l);
    else
      run_edge_lanes<4>(edge_probe_body<4, Form>(worlds, edges, out, params), edges.count, l);
  });
}

}  // namespace aerobatch::detail
