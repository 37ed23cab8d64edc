// The batched edge checker's per-edge work (planners/edge_check.h), shared by the one-thread-per-
// edge parallel_for of either backend and the CUDA kernel whose lanes refill
// (planners/edge_check_lanes.cu): which field an edge traces, where its trace begins, one advance
// of it, and where its result goes. Internal to planners/ (and bench/edge_footprint.h, which
// replays it with recording loads).
#pragma once

#include <cstdint>
#include <type_traits>

#include "kernels/core/host_device.h"
#include "kernels/trace/esdf_brick_field.h"
#include "planners/edge_check.h"
#include "planners/edge_probe.h"
#include "planners/edge_trace.h"

namespace aerobatch::detail {

// Edge i's result into `out` (bound_samples where it has them)
AB_HD_INLINE void store_edge_result(const EdgeResultView& out, int64_t i,
                                    const EdgeCheckResult& r) {
  out.free[i] = r.free ? 1 : 0;
  out.free_length_m[i] = r.free_length_m;
  out.samples[i] = r.samples;
  if (out.bound_samples) out.bound_samples[i] = r.bound_samples;
}

// Load, ByteLoad: how the field's floats and the bounds' bytes are read (the kernels' plain
// loads; bench/edge_footprint.h's recording ones).
template <class Load = PlainLoad, class ByteLoad = PlainByteLoad>
struct EdgeBodyOf {
  EsdfBatchView worlds;
  EdgeBatchView edges;
  EdgeResultView out;
  float clearance_m;
  int32_t max_steps;
  bool cell_memo;
  bool cell_slope;
  CellBoundBatchView bound;
  float bound_switch_m;
  CornerQuadBatchView quads;
  EsdfBrickBatchView bricks;

  AB_HD_INLINE EdgeTrace begin(int64_t i) const { return edge_trace_begin(edges.a[i], edges.b[i]); }
  // up to `steps` more steps of edge i's trace, through the field its params name; `memo` is the
  // state of that field's one-cell memo (where it has one), carried from round to round and
  // edge to edge by a lane that pauses its traces (any state of this batch's fields gives the
  // same results)
  AB_HD_INLINE void advance(EdgeTrace& e, int64_t i, int32_t steps, CellMemo& memo) const {
    const int32_t env = edges.env[i];
    const EsdfEnvField<Load> field = esdf_env_field<Load>(worlds, env);
    using Quads = EsdfCornerQuadField<PlainQuadLoad, Load>;
    if (bound.code) {
      advance_on(
          e, EsdfBoundedField<Load, ByteLoad>(field, bound.env(env, worlds.shape), bound.quantum_m),
          bound_switch_m, steps, memo);
    } else if (quads.quads) {
      const Quads q = esdf_corner_quad_field<PlainQuadLoad>(field, quads, env);
      if (cell_memo)
        advance_on(e, CellMemoOf<Quads>(q), 0.0f, steps, memo);
      else
        advance_on(e, q, 0.0f, steps, memo);
    } else if (cell_memo) {
      if (bricks.bricks)
        cell_slope ? advance_memo<AnyGrid, true, true>(e, i, steps, memo)
                   : advance_memo<AnyGrid, false, true>(e, i, steps, memo);
      else
        cell_slope ? advance_memo<AnyGrid, true>(e, i, steps, memo)
                   : advance_memo(e, i, steps, memo);
    } else if (bricks.bricks) {
      const EsdfBrickField<Load> f = esdf_brick_field(field, bricks, env);
      if (cell_slope)
        advance_on(e, with_cell_slope(f, worlds.resolution_m), 0.0f, steps, memo);
      else
        advance_on(e, f, 0.0f, steps, memo);
    } else if (cell_slope) {
      advance_on(e, with_cell_slope(field, worlds.resolution_m), 0.0f, steps, memo);
    } else {
      advance_on(e, field, 0.0f, steps, memo);
    }
  }
  // advance() for a batch with neither bounds nor corner quads and the memo on (the default),
  // without the other fields' code: the kernel for it needs fewer registers. Form: the worlds'
  // GridForm (a kernel's, from with_grid_form, or AnyGrid).
  // kSlope: with the cell-slope stride (cell_slope). kBricks: on the worlds' bricks (bricks).
  template <class Form = AnyGrid, bool kSlope = false, bool kBricks = false>
  AB_HD_INLINE void advance_memo(EdgeTrace& e, int64_t i, int32_t steps, CellMemo& memo) const {
    const int32_t env = edges.env[i];
    using Field = EsdfEnvField<Load, Form>;
    const Field flat = esdf_env_field<Load, Form>(worlds, env);
    if constexpr (kBricks) {
      const CellMemoOf<EsdfBrickField<Load, Form>> f(esdf_brick_field(flat, bricks, env));
      if constexpr (kSlope)
        advance_on(e, with_cell_slope(f, worlds.resolution_m), 0.0f, steps, memo);
      else
        advance_on(e, f, 0.0f, steps, memo);
    } else {
      const CellMemoOf<Field> f(flat);
      if constexpr (kSlope)
        advance_on(e, with_cell_slope(f, worlds.resolution_m), 0.0f, steps, memo);
      else
        advance_on(e, f, 0.0f, steps, memo);
    }
  }
  // the default field or its bricks, through the memo: advance_memo's
  AB_HD_INLINE bool plain_memo() const { return !bound.code && !quads.quads && cell_memo; }
  template <class Field>
  AB_HD_INLINE void advance_on(EdgeTrace& e, Field f, float switch_m, int32_t steps,
                               CellMemo& memo) const {
    CellMemo* m = memo_state(f);
    if (m) *m = memo;
    edge_trace_advance(e, f, clearance_m, max_steps, switch_m, steps);
    if (m) memo = *m;
  }
  AB_HD_INLINE void store(int64_t i, const EdgeCheckResult& r) const {
    store_edge_result(out, i, r);
  }
  // the whole check of edge i in one go: check_edge's result, bit for bit
  AB_HD void operator()(int64_t i) const {
    EdgeTrace e = begin(i);
    CellMemo memo;
    advance(e, i, max_steps, memo);
    store(i, e.result);
  }
};
using EdgeBody = EdgeBodyOf<>;

// The body check_edges runs for these worlds, edges, results and params.
template <class Load = PlainLoad, class ByteLoad = PlainByteLoad>
EdgeBodyOf<Load, ByteLoad> edge_body(const EsdfBatchView& worlds, const EdgeBatchView& edges,
                                     const EdgeResultView& out, const EdgeCheckParams& p) {
  return {worlds,           edges,       out,          p.clearance_m(),
          p.max_steps,      p.cell_memo, p.cell_slope, p.bound,
          p.bound_switch_m, p.quads,     p.bricks};
}

// The per-edge work of check_edges with params.probe_points = P (planners/edge_probe.h), on the
// exact field of the worlds' GridForm (Form: a kernel's, from with_grid_form, or AnyGrid), through
// the one-cell memo where kMemo (params.cell_memo): a round's samples read it in turn, the h sample
// first, so that points of one cell load it once, and the lanes carry it from round to round;
// each sample striding ahead by the cell slope where kSlope (params.cell_slope); the corners read
// from the worlds' bricks where kBricks (params.bricks, with the memo).
template <int P, class Form = AnyGrid, bool kMemo = true, bool kSlope = false, bool kBricks = false,
          class Load = PlainLoad>
struct EdgeProbeBodyOf {
  EsdfBatchView worlds;
  EdgeBatchView edges;
  EdgeResultView out;
  float clearance_m;
  int32_t max_steps;
  EsdfBrickBatchView bricks;

  AB_HD_INLINE EdgeProbeTrace begin(int64_t i) const {
    return edge_probe_begin(edges.a[i], edges.b[i]);
  }
  // up to `rounds` more rounds of edge i's check; `memo` as for EdgeBodyOf::advance
  AB_HD_INLINE void advance(EdgeProbeTrace& e, int64_t i, int32_t rounds, CellMemo& memo) const {
    const int32_t env = edges.env[i];
    const EsdfEnvField<Load, Form> flat = esdf_env_field<Load, Form>(worlds, env);
    if constexpr (kBricks)
      advance_on(e, esdf_brick_field(flat, bricks, env), rounds, memo);
    else
      advance_on(e, flat, rounds, memo);
  }
  template <class Field>
  AB_HD_INLINE void advance_on(EdgeProbeTrace& e, const Field& f, int32_t rounds,
                               CellMemo& memo) const {
    if constexpr (kMemo) {
      const CellMemoOf<Field> m(f, memo);
      if constexpr (kSlope)
        edge_probe_advance<P>(e, with_cell_slope(m, worlds.resolution_m), clearance_m, max_steps,
                              rounds);
      else
        edge_probe_advance<P>(e, m, clearance_m, max_steps, rounds);
      memo = m.memo;
    } else if constexpr (kSlope) {
      edge_probe_advance<P>(e, with_cell_slope(f, worlds.resolution_m), clearance_m, max_steps,
                            rounds);
    } else {
      edge_probe_advance<P>(e, f, clearance_m, max_steps, rounds);
    }
  }
  AB_HD_INLINE void store(int64_t i, const EdgeCheckResult& r) const {
    store_edge_result(out, i, r);
  }
  AB_HD void operator()(int64_t i) const {
    EdgeProbeTrace e = begin(i);
    CellMemo memo;
    advance(e, i, max_steps, memo);
    store(i, e.result);
  }
};

template <int P, class Form = AnyGrid, bool kMemo = true, bool kSlope = false, bool kBricks = false>
EdgeProbeBodyOf<P, Form, kMemo, kSlope, kBricks> edge_probe_body(const EsdfBatchView& worlds,
                                                                 const EdgeBatchView& edges,
                                                                 const EdgeResultView& out,
                                                                 const EdgeCheckParams& p) {
  return {worlds, edges, out, p.clearance_m(), p.max_steps, p.bricks};
}

// f(body) with the probe body of params (probe_points, cell_memo, cell_slope, bricks) on fields
// of Form
template <class Form = AnyGrid, class F>
void with_edge_probe_body(const EsdfBatchView& worlds, const EdgeBatchView& edges,
                          const EdgeResultView& out, const EdgeCheckParams& p, F&& f) {
  const auto pick = [&](auto memo, auto slope, auto on_bricks) {
    constexpr bool kMemo = decltype(memo)::value, kSlope = decltype(slope)::value,
                   kBricks = decltype(on_bricks)::value;
    if (p.probe_points == 2)
      f(edge_probe_body<2, Form, kMemo, kSlope, kBricks>(worlds, edges, out, p));
    else
      f(edge_probe_body<3, Form, kMemo, kSlope, kBricks>(worlds, edges, out, p));
  };
  using Yes = std::true_type;
  using No = std::false_type;
  if (p.bricks.bricks)  // with the memo only (check_edges refuses the rest)
    p.cell_slope ? pick(Yes{}, Yes{}, Yes{}) : pick(Yes{}, No{}, Yes{});
  else if (p.cell_memo)
    p.cell_slope ? pick(Yes{}, Yes{}, No{}) : pick(Yes{}, No{}, No{});
  else
    p.cell_slope ? pick(No{}, Yes{}, No{}) : pick(No{}, No{}, No{});
}

#if AEROBATCH_WITH_CUDA
// body over edges [0, n) on the CUDA device, lanes refilled as params' lane_* fields say; the
// kernel of the default field compiled for params.lane_blocks_per_sm
void check_edges_lanes_cuda(const EdgeBody& body, int64_t n, const EdgeCheckParams& params);

// check_edges with params.texture set (planners/edge_check_texture.cu): the lanes on the atlas,
// every batch size
void check_edges_texture_cuda(const EsdfBatchView& worlds, const EdgeBatchView& edges,
                              const EdgeResultView& out, const EdgeCheckParams& params);

// check_edges with params.probe_points set, batches of kLaneMinEdges or more
// (planners/edge_check_probe.cu): the lanes on rounds of probes, params.lane_steps rounds at a time
void check_edges_probe_cuda(const EsdfBatchView& worlds, const EdgeBatchView& edges,
                            const EdgeResultView& out, const EdgeCheckParams& params);
#endif

}  // namespace aerobatch::detail
