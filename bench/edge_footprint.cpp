#include "bench/edge_footprint.h"

#include <algorithm>
#include <vector>

#include "bench/recording_load.h"
#include "kernels/trace/esdf_brick_field.h"
#include "planners/edge_check_body.h"

namespace aerobatch::bench {

namespace {

int64_t distinct(std::vector<uint64_t>& v) {
  std::sort(v.begin(), v.end());
  return std::unique(v.begin(), v.end()) - v.begin();
}

}  // namespace

EdgeFootprint edge_footprint(const EsdfBatchView& worlds, const std::vector<Vec3>& a,
                             const std::vector<Vec3>& b, const std::vector<int32_t>& env,
                             const EdgeCheckParams& params) {
  const size_t n_worlds = size_t(worlds.n_envs);
  // each world's edges, in their order, so that a world replays on one thread
  std::vector<std::vector<size_t>> by_world(n_worlds);
  for (size_t i = 0; i < env.size(); ++i) by_world[size_t(env[i])].push_back(i);
  std::vector<int64_t> float_loads(n_worlds), code_loads(n_worlds), edge_sectors(n_worlds),
      world_sectors(n_worlds), edge_lines(n_worlds), brick_sectors(n_worlds), brick_lines(n_worlds);
  const GridShape s = worlds.shape;
  const BrickLayout bricks = brick_layout(s);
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
    r.keep_addresses = true;
    active_recorder = &r;
    const float* field = worlds.distance_m + w * s.voxels();
    std::vector<uint64_t> lines, b_sectors, b_lines;
    for (size_t i : by_world[size_t(w)]) {
      EdgeTrace e = body.begin(int64_t(i));
      CellMemo memo;
      body.advance(e, int64_t(i), params.max_steps, memo);
      edge_sectors[size_t(w)] += r.take_trail();
      lines.clear(), b_sectors.clear(), b_lines.clear();
      for (const uintptr_t address : r.addresses) {
        const int64_t v = reinterpret_cast<const float*>(address) - field;
        const int32_t x = int32_t(v % s.nx), y = int32_t(v / s.nx % s.ny),
                      z = int32_t(v / (int64_t(s.nx) * s.ny));
        lines.push_back(uint64_t(v) / 32);
        b_sectors.push_back(bricks.at(x, y, z) / 8);
        b_lines.push_back(bricks.at(x, y, z) / 32);
      }
      r.addresses.clear();
      edge_lines[size_t(w)] += distinct(lines);
      brick_sectors[size_t(w)] += distinct(b_sectors);
      brick_lines[size_t(w)] += distinct(b_lines);
    }
    float_loads[size_t(w)] = r.float_loads;
    code_loads[size_t(w)] = r.code_loads;
    world_sectors[size_t(w)] = LoadRecorder::count(r.float_seen) + LoadRecorder::count(r.code_seen);
    active_recorder = nullptr;
  }
  EdgeFootprint f;
  f.edges = int64_t(env.size());
  double fl = 0, cl = 0, es = 0, ws = 0, el = 0, bs = 0, bl = 0;  // summed in world order
  for (size_t w = 0; w < n_worlds; ++w) {
    if (by_world[w].empty()) continue;
    ++f.worlds;
    fl += double(float_loads[w]), cl += double(code_loads[w]), es += double(edge_sectors[w]),
        ws += double(world_sectors[w]);
    el += double(edge_lines[w]), bs += double(brick_sectors[w]), bl += double(brick_lines[w]);
  }
  if (f.edges > 0) {
    f.float_bytes_per_edge = 4.0 * fl / double(f.edges);
    f.code_bytes_per_edge = cl / double(f.edges);
    f.sectors_per_edge = es / double(f.edges);
    f.lines_per_edge = el / double(f.edges);
    f.brick_sectors_per_edge = bs / double(f.edges);
    f.brick_lines_per_edge = bl / double(f.edges);
    f.sectors_per_world = ws / double(f.worlds);
  }
  return f;
}

}  // namespace aerobatch::bench
