// The batched edge checker's rounds of probes (EdgeCheckParams::probe_points,
// planners/edge_probe.h) on the CUDA lanes that refill (planners/edge_lanes.cuh): each lane
// advances its edge params.lane_steps rounds at a time, each round's P samples loaded together. The
// same results as the one-thread-per-edge body on either backend, bit for bit
// (tests/test_plan_edges_probe.cpp).
#include "planners/edge_check_body.h"
#include "planners/edge_lanes.cuh"

namespace aerobatch::detail {

void check_edges_probe_cuda(const EsdfBatchView& worlds, const EdgeBatchView& edges,
                            const EdgeResultView& out, const EdgeCheckParams& params) {
  const EdgeLaneLaunch l = edge_lane_launch(params);
  with_grid_form(worlds, [&](auto form) {
    with_edge_probe_body<decltype(form)>(worlds, edges, out, params, [&](const auto& body) {
      run_edge_lanes<4>(body, edges.count, l);
    });
  });
}

}  // namespace aerobatch::detail
