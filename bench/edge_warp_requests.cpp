#include "bench/edge_warp_requests.h"

#include <algorithm>
#include <numeric>

#include "bench/warp_request_counts.h"
#include "kernels/trace/esdf_field.h"
#include "planners/edge_trace.h"

namespace aerobatch::bench {

namespace {

// The plain field, noting the base corner of each sample's cell
struct NotingField {
  EsdfEnvField<> field;
  std::vector<const float*>* cells;
  float operator()(Vec3 p) const {
    const EsdfCell k = field.cell(p);
    cells->push_back(k.c000);
    float c[8];
    field.load_corners(k, c);
    return blend_corners(c, k);
  }
};

// 21 bits of x, y and z interleaved, x lowest
uint64_t morton(uint32_t x, uint32_t y, uint32_t z) {
  uint64_t m = 0;
  for (int bit = 0; bit < 21; ++bit)
    m |= (uint64_t((x >> bit) & 1u) << (3 * bit)) | (uint64_t((y >> bit) & 1u) << (3 * bit + 1)) |
         (uint64_t((z >> bit) & 1u) << (3 * bit + 2));
  return m;
}

EdgeWarpRequests lockstep(const std::vector<std::vector<const float*>>& cells,
                          const std::vector<size_t>& order, const EsdfBatchView& worlds) {
  const int64_t row = worlds.shape.nx, plane = row * worlds.shape.ny;
  const int64_t dx = worlds.shape.nx > 1 ? 1 : 0, dy = worlds.shape.ny > 1 ? row : 0,
                dz = worlds.shape.nz > 1 ? plane : 0;
  const int64_t offsets[8] = {0, dx, dy, dy + dx, dz, dz + dx, dz + dy, dz + dy + dx};
  RequestCounts c;
  std::vector<uint64_t> bytes;
  for (size_t w0 = 0; w0 < order.size(); w0 += 32) {
    const size_t w1 = std::min(order.size(), w0 + 32);
    size_t steps = 0;
    for (size_t l = w0; l < w1; ++l) steps = std::max(steps, cells[order[l]].size());
    for (size_t s = 0; s < steps; ++s)
      for (const int64_t off : offsets) {
        for (size_t l = w0; l < w1; ++l) {
          const std::vector<const float*>& cl = cells[order[l]];
          if (s >= cl.size() || (s > 0 && cl[s] == cl[s - 1])) continue;  // ended, or the memo's
          bytes.push_back(uint64_t(reinterpret_cast<uintptr_t>(cl[s] + off)));
        }
        count_request(bytes, c);
      }
  }
  EdgeWarpRequests r;
  r.edges = int64_t(order.size());
  if (r.edges > 0) {
    r.requests_per_edge = double(c.requests) / double(r.edges);
    r.lines_per_edge = double(c.lines) / double(r.edges);
    r.sectors_per_edge = double(c.sectors) / double(r.edges);
  }
  return r;
}

}  // namespace

EdgeOrderRequests edge_warp_requests(const EsdfBatchView& worlds, const std::vector<Vec3>& a,
                                     const std::vector<Vec3>& b, const std::vector<int32_t>& env,
                                     const EdgeCheckParams& params) {
  const size_t n = env.size();
  std::vector<std::vector<const float*>> cells(n);
#pragma omp parallel for schedule(dynamic, 256)
  for (int64_t i = 0; i < int64_t(n); ++i) {
    const NotingField f{esdf_env_field(worlds, env[size_t(i)]), &cells[size_t(i)]};
    check_edge(f, a[size_t(i)], b[size_t(i)], params.clearance_m(), params.max_steps);
  }
  std::vector<size_t> given(n);
  std::iota(given.begin(), given.end(), size_t(0));
  // sorted: by world, then by the Morton code of the canonical start's cell (where the trace
  // begins), ties in the given order
  std::vector<uint64_t> key(n);
  const int64_t row = worlds.shape.nx, plane = row * worlds.shape.ny;
  for (size_t i = 0; i < n; ++i) {
    const int64_t idx = cells[i].empty() ? 0 : cells[i][0] - worlds.env(env[i]);
    key[i] =
        morton(uint32_t(idx % row), uint32_t((idx / row) % worlds.shape.ny), uint32_t(idx / plane));
  }
  std::vector<size_t> sorted = given;
  std::stable_sort(sorted.begin(), sorted.end(), [&](size_t p, size_t q) {
    return env[p] != env[q] ? env[p] < env[q] : key[p] < key[q];
  });
  return {lockstep(cells, given, worlds), lockstep(cells, sorted, worlds)};
}

}  // namespace aerobatch::bench
