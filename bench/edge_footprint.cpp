#include "bench/edge_footprint.h"

#include <vector>

#include "bench/recording_load.h"
#include "planners/edge_check_body.h"

namespace aerobatch::bench {

EdgeFootprint edge_footprint(const EsdfBatchView& worlds, const std::vector<Vec3>& a,
                             const std::vector<Vec3>& b, const std::vector<int32_t>& env,
                             const EdgeCheckParams& params) {
  const size_t n_worlds = size_t(worlds.n_envs);
  // each world's edges, in their order, so that a world replays on one thread
  std::vector<std::vector<size_t>> by_world(n_worlds);
  for (size_t i = 0; i < env.size(); ++i) by_world[size_t(env[i])].push_back(i);
  std::vector<int64_t> float_loads(n_worlds), code_loads(n_worlds), edge_sectors(n_worlds),
      world_sectors(n_worlds);
  const CellBoundBatchView& bound = params.bound;
  // check_edges' own per-edge body, reading through the recording loads
  const auto body = detail::edge_body<RecordingLoad, RecordingByteLoad>(
      worlds, EdgeBatchView{a.data(), b.data(), env.data(), int64_t(env.size())}, {}, params);
#pragma omp parallel for schedule(dynamic)
  for (int64_t w = 0; w < int64_t(n_worlds); ++w) {
    if (by_world[size_t(w)].empty()) continue;
    LoadRecorder r;
    r.watch(worlds.distance_m + w * worlds.shape.voxels(),
            bound.code ? bound.env(w, worlds.shape) : nullptr, worlds.shape.voxels());
    r.keep_trail = true;
    active_recorder = &r;
    for (size_t i : by_world[size_t(w)]) {
      EdgeTrace e = body.begin(int64_t(i));
      CellMemo memo;
      body.advance(e, int64_t(i), params.max_steps, memo);
      edge_sectors[size_t(w)] += r.take_trail();
    }
    float_loads[size_t(w)] = r.float_loads;
    code_loads[size_t(w)] = r.code_loads;
    world_sectors[size_t(w)] = LoadRecorder::count(r.float_seen) + LoadRecorder::count(r.code_seen);
    active_recorder = nullptr;
  }
  EdgeFootprint f;
  f.edges = int64_t(env.size());
  double fl = 0, cl = 0, es = 0, ws = 0;  // summed in world order: the same every run
  for (size_t w = 0; w < n_worlds; ++w) {
    if (by_world[w].empty()) continue;
    ++f.worlds;
    fl += double(float_loads[w]), cl += double(code_loads[w]), es += double(edge_sectors[w]),
        ws += double(world_sectors[w]);
  }
  if (f.edges > 0) {
    f.float_bytes_per_edge = 4.0 * fl / double(f.edges);
    f.code_bytes_per_edge = cl / double(f.edges);
    f.sectors_per_edge = es / double(f.edges);
    f.sectors_per_world = ws / double(f.worlds);
  }
  return f;
}

}  // namespace aerobatch::bench
