// The fast edge checks (EdgeCheckParams::texture): the refilling lanes (planners/edge_lanes.cuh)
// tracing the worlds' texture atlas (envs/esdf_texture.h), one filtered fetch a sample, with the
// fetch lowered by its error bound so that every stride is one the exact interpolant allows.
#include "envs/esdf_texture_field.cuh"
#include "planners/edge_check_body.h"
#include "planners/edge_lanes.cuh"

namespace aerobatch::detail {

namespace {

// A lower bound of the exact interpolant d~ at p: the fetch less texture_error_bound_m. A trace
// on it strides at most as far as one on d~ could (the stride is the bound's slack over d~'s
// Lipschitz constant), so a free verdict keeps check_edge's guarantee.
struct TextureLowerField {
  TextureEnvField fetch;
  TexturePrecision precision;
  __device__ __forceinline__ float operator()(Vec3 p) const {
    const float v = fetch(p);
    return v - texture_error_bound_m(v, fetch.resolution_m, precision);
  }
};

struct TextureEdgeBody {
  EsdfBatchView worlds;
  EdgeBatchView edges;
  EdgeResultView out;
  TextureFieldOf field_of;
  TexturePrecision precision;
  float clearance_m;
  int32_t max_steps;

  __device__ EdgeTrace begin(int64_t i) const { return edge_trace_begin(edges.a[i], edges.b[i]); }
  __device__ void advance(EdgeTrace& e, int64_t i, int32_t steps, CellMemo&) const {
    const TextureLowerField f{field_of(edges.env[i]), precision};
    edge_trace_advance(e, f, clearance_m, max_steps, 0.0f, steps);
  }
  __device__ void store(int64_t i, const EdgeCheckResult& r) const { store_edge_result(out, i, r); }
};

}  // namespace

void check_edges_texture_cuda(const EsdfBatchView& worlds, const EdgeBatchView& edges,
                              const EdgeResultView& out, const EdgeCheckParams& p) {
  const TextureEdgeBody body{
      worlds,          edges,      out, texture_field_of(worlds, p.texture), p.texture.precision,
      p.clearance_m(), p.max_steps};
  // a lane step of 0 (a thread per edge elsewhere) is one round of the whole budget here
  EdgeLaneLaunch l = edge_lane_launch(p);
  if (l.steps == 0) l.steps = p.max_steps;
  run_edge_lanes<0>(body, edges.count, l);
}

}  // namespace aerobatch::detail
