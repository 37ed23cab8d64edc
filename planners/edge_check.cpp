#include "planners/edge_check.h"

#include <string>

#include "host/error.h"
#include "host/parallel_for.h"
#include "planners/edge_check_body.h"

namespace aerobatch {

namespace {

void validate(const EdgeCheckParams& p) {
  if (!(p.robot_radius_m >= 0.0f))
    throw InputError("robot_radius", number_text(p.robot_radius_m), ">= 0");
  if (!(p.margin_m >= 0.0f)) throw InputError("margin", number_text(p.margin_m), ">= 0");
  if (p.max_steps < 1) throw InputError("max_steps", std::to_string(p.max_steps), ">= 1");
  // a switch far below the clearance's float spacing could make a bound stride of zero
  if (p.bound.code && !(p.bound_switch_m >= 1e-3f && p.bound_switch_m <= 1e3f))
    throw InputError("bound_switch", number_text(p.bound_switch_m), "[0.001, 1000] metres");
  if (p.lane_steps < 0 || p.lane_steps > 64)
    throw InputError("lane_steps", std::to_string(p.lane_steps), "0 (off) .. 64");
  const int b = p.lane_blocks_per_sm;
  if (b != 4 && b != 5 && b != 6 && b != 8)
    throw InputError("lane_blocks_per_sm", std::to_string(b), "4, 5, 6 or 8");
  if (p.lane_resident_blocks < 0 || p.lane_resident_blocks > 32)
    throw InputError("lane_resident_blocks", std::to_string(p.lane_resident_blocks),
                     "0 (as many as fit) .. 32");
  if (p.lane_region_voxels < 0 || p.lane_region_voxels > 4096)
    throw InputError("lane_region_voxels", std::to_string(p.lane_region_voxels),
                     "0 (the batch's order) .. 4096");
  if (p.bound.code && !(p.bound.quantum_m > 0.0f))
    throw InputError("bound.quantum", number_text(p.bound.quantum_m), "> 0 metres");
  if (p.texture.texture && (p.bound.code || p.quads.quads))
    throw InputError("texture", "set", "not with bound or quads (each is a field of its own)");
  if (p.cell_slope && (p.bound.code || p.quads.quads || p.texture.texture))
    throw InputError("cell_slope", "true",
                     "the exact field only (not with bound, quads or texture)");
  if (p.cell_slope && b != 4)
    throw InputError("lane_blocks_per_sm", std::to_string(b),
                     "4 with cell_slope (its kernel is compiled for 4 blocks an SM only)");
  if (p.probe_points != 0 &&
      (p.probe_points < kEdgeProbeMinPoints || p.probe_points > kEdgeProbeMaxPoints))
    throw InputError("probe_points", std::to_string(p.probe_points), "0 (the march), 2 or 3");
  if (p.probe_points && (p.bound.code || p.quads.quads || p.texture.texture))
    throw InputError("probe_points", std::to_string(p.probe_points),
                     "0 with bound, quads or texture (the probes read the exact field)");
  if (p.probe_points && b != 4)
    throw InputError("lane_blocks_per_sm", std::to_string(b),
                     "4 with probe_points (its kernel is compiled for 4 blocks an SM only)");
  if (p.bricks.bricks && (p.bound.code || p.quads.quads || p.texture.texture))
    throw InputError("bricks", "set",
                     "not with bound, quads or texture (each reads a field of its own)");
  if (p.bricks.bricks && p.probe_points && !p.cell_memo)
    throw InputError("cell_memo", "false", "true with bricks and probe_points");
  if (p.bricks.bricks && b != 4)
    throw InputError("lane_blocks_per_sm", std::to_string(b),
                     "4 with bricks (their kernel is compiled for 4 blocks an SM only)");
  if (p.texture.texture && p.texture.tiles_x < 1)
    throw InputError("texture.tiles_x", std::to_string(p.texture.tiles_x), ">= 1");
}

}  // namespace

void check_edges(Backend backend, const EsdfBatchView& worlds, const EdgeBatchView& edges,
                 const EdgeResultView& out, const EdgeCheckParams& params) {
  validate(params);
  if (params.texture.texture && backend != Backend::kCuda)
    throw InputError("texture", "set", "the cuda backend only (a texture atlas is a CUDA object)");
  const detail::EdgeBody body = detail::edge_body(worlds, edges, out, params);
#if AEROBATCH_WITH_CUDA
  if (params.texture.texture) {
    detail::check_edges_texture_cuda(worlds, edges, out, params);
    return;
  }
  const bool lanes =
      backend == Backend::kCuda && params.lane_steps > 0 && edges.count >= kLaneMinEdges;
  if (lanes && params.probe_points) {
    detail::check_edges_probe_cuda(worlds, edges, out, params);
    return;
  }
  if (lanes) {
    detail::check_edges_lanes_cuda(body, edges.count, params);
    return;
  }
#endif
  if (params.probe_points)
    detail::with_edge_probe_body(worlds, edges, out, params, [&](const auto& probe) {
      parallel_for(backend, edges.count, probe);
    });
  else
    parallel_for(backend, edges.count, body);
  detail::backend_synchronize(backend);
}

EdgeResults check_edges_host(Backend backend, const EsdfBatchView& worlds,
                             const std::vector<Vec3>& a, const std::vector<Vec3>& b,
                             const std::vector<int32_t>& env, const EdgeCheckParams& params) {
  if (a.size() != b.size() || a.size() != env.size())
    throw InputError("edges",
                     std::to_string(a.size()) + "/" + std::to_string(b.size()) + "/" +
                         std::to_string(env.size()),
                     "equal counts of a, b and env");
  for (int32_t e : env)
    if (e < 0 || e >= worlds.n_envs)
      throw InputError("env", std::to_string(e), "0.." + std::to_string(worlds.n_envs - 1));
  const int64_t n = int64_t(a.size());
  Buffer<Vec3> d_a = buffer_from_host(backend, a), d_b = buffer_from_host(backend, b);
  Buffer<int32_t> d_env = buffer_from_host(backend, env);
  Buffer<uint8_t> d_free(backend, n);
  Buffer<float> d_len(backend, n);
  Buffer<int32_t> d_samples(backend, n), d_bound_samples(backend, n);
  check_edges(backend, worlds, EdgeBatchView{d_a.data(), d_b.data(), d_env.data(), n},
              EdgeResultView{d_free.data(), d_len.data(), d_samples.data(), d_bound_samples.data()},
              params);
  EdgeResults r;
  r.free = d_free.to_host();
  r.free_length_m = d_len.to_host();
  r.samples = d_samples.to_host();
  r.bound_samples = d_bound_samples.to_host();
  return r;
}

}  // namespace aerobatch
