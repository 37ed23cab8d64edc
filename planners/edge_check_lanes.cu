// The batched edge checker on CUDA with lanes that refill (planners/edge_lanes.cuh) on the
// worlds' exact field. One thread per edge makes a warp wait for its longest trace: on dense
// forests the longest of 32 edges takes 6.6x the mean's samples (bench_plan), near-tangent edges
// crawling at slack just above the threshold. Here a warp pays about the mean, plus a round's
// overhead (a ballot, sometimes an atomic, the trace's prologue) every `steps` steps. Every result
// is the one-thread-per-edge kernel's bit for bit (tests/test_plan_edges.cpp on the cuda backend).
#include "planners/edge_check_body.h"
#include "planners/edge_lanes.cuh"

namespace aerobatch::detail {

namespace {

// EdgeBody::advance_memo's field only, on fields of the worlds' GridForm (with_grid_form: no
// branch a sample): every field in one body takes 64 registers, as the memo's alone at 4 blocks
// an SM does
template <class Form, bool kSlope, bool kBricks = false>
struct PlainMemoBody : EdgeBody {
  AB_HD_INLINE void advance(EdgeTrace& e, int64_t i, int32_t steps, CellMemo& memo) const {
    advance_memo<Form, kSlope, kBricks>(e, i, steps, memo);
  }
};

}  // namespace

void check_edges_lanes_cuda(const EdgeBody& body, int64_t n, const EdgeCheckParams& params) {
  const EdgeLaneLaunch l = edge_lane_launch(params);
  const int32_t blocks_per_sm = params.lane_blocks_per_sm;
  if (!body.plain_memo()) {
    run_edge_lanes<0>(body, n, l);
    return;
  }
  with_grid_form(body.worlds, [&](auto form) {
    using Form = decltype(form);
    if (body.bricks.bricks) {  // compiled for the default's 4 blocks an SM only
      if (body.cell_slope)
        run_edge_lanes<4>(PlainMemoBody<Form, true, true>{body}, n, l);
      else
        run_edge_lanes<4>(PlainMemoBody<Form, false, true>{body}, n, l);
      return;
    }
    if (body.cell_slope) {  // compiled for the default's 4 blocks an SM only
      run_edge_lanes<4>(PlainMemoBody<Form, true>{body}, n, l);
      return;
    }
    const PlainMemoBody<Form, false> memo_body{body};
    if (blocks_per_sm == 5)
      run_edge_lanes<5>(memo_body, n, l);
    else if (blocks_per_sm == 6)
      run_edge_lanes<6>(memo_body, n, l);
    else if (blocks_per_sm == 8)
      run_edge_lanes<8>(memo_body, n, l);
    else
      run_edge_lanes<4>(memo_body, n, l);
  });
}

}  // namespace aerobatch::detail
