#include "bench/render_warp_requests.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "bench/recording_load.h"
#include "bench/warp_request_counts.h"
#include "kernels/trace/esdf_field.h"

namespace aerobatch::bench {

namespace {

using Sample =
    std::array<uint64_t, 8>;  // corner offsets in floats from the env's field, c000..c111

using Counts = RequestCounts;

// The requests of a sample in `layout`, and the byte offset of each.
int requests_of(int layout) { return layout == kFloatField ? 8 : (layout == kCornerPairs ? 4 : 2); }
uint64_t request_bytes(int layout, const Sample& s, int slot) {
  switch (layout) {
    case kFloatField: return 4 * s[size_t(slot)];
    case kCornerPairs: return 8 * s[size_t(slot == 0 ? 0 : (slot == 1 ? 1 : (slot == 2 ? 4 : 5)))];
    case kCornerQuads: return 16 * s[slot == 0 ? 0 : 1];  // voxel c000, then its +x neighbour
    default: return 32 * s[0] + 16 * uint64_t(slot);      // the cell's record, two halves
  }
}

// Every request of a sample step of the warp: for each layout, memo or not, and load slot, the
// lanes whose ray has a sample `at[lane]` (ray_of[lane] < rays.size()).
void count_step(const std::vector<std::vector<Sample>>& rays, const std::vector<size_t>& ray_of,
                const std::vector<size_t>& at, std::vector<uint64_t>& bytes,
                std::array<std::array<Counts, 2>, kCornerLayouts>& counts) {
  for (int layout = 0; layout < kCornerLayouts; ++layout)
    for (int memo = 0; memo < 2; ++memo)
      for (int slot = 0; slot < requests_of(layout); ++slot) {
        for (size_t lane = 0; lane < ray_of.size(); ++lane) {
          if (ray_of[lane] >= rays.size()) continue;
          const std::vector<Sample>& l = rays[ray_of[lane]];
          const size_t i = at[lane];
          if (i >= l.size()) continue;                            // this lane's ray has ended
          if (memo && i > 0 && l[i][0] == l[i - 1][0]) continue;  // the memo's cell
          bytes.push_back(request_bytes(layout, l[i], slot));
        }
        count_request(bytes, counts[size_t(layout)][size_t(memo)]);
      }
}

// The lanes schedule over one image's rays (in the kernel's order): 32 lanes, rounds of `k`
// samples; at a round's end, once `refill_at` lanes or more have ended their rays (or all that
// still have one), each of those takes the next ray. Returns the lockstep samples (each round
// costs its longest lane's).
int64_t count_lanes(const std::vector<std::vector<Sample>>& rays, int k, int refill_at,
                    std::array<std::array<Counts, 2>, kCornerLayouts>& counts) {
  const size_t kIdle = rays.size() + 1;  // a lane whose ray has ended, waiting for the next
  std::vector<size_t> ray_of(32), at(32, 0), step_at(32);
  std::vector<uint64_t> bytes;
  size_t next = 0;
  for (size_t& r : ray_of) r = next < rays.size() ? next++ : rays.size();
  int64_t lockstep = 0;
  for (;;) {
    int idle = 0, working = 0;
    for (size_t r : ray_of) idle += r == kIdle, working += r < rays.size();
    if (idle > 0 && (idle >= refill_at || working == 0))
      for (size_t lane = 0; lane < 32; ++lane)
        if (ray_of[lane] == kIdle) ray_of[lane] = next < rays.size() ? next++ : rays.size();
    bool busy = false;
    for (size_t r : ray_of) busy = busy || r < rays.size();
    if (!busy) return lockstep;
    size_t longest = 0;
    for (size_t lane = 0; lane < 32; ++lane)
      if (ray_of[lane] < rays.size())
        longest = std::max(longest, std::min(size_t(k), rays[ray_of[lane]].size() - at[lane]));
    for (size_t j = 0; j < longest; ++j) {
      for (size_t lane = 0; lane < 32; ++lane) step_at[lane] = at[lane] + j;
      count_step(rays, ray_of, step_at, bytes, counts);
    }
    lockstep += int64_t(std::max<size_t>(longest, 1));
    for (size_t lane = 0; lane < 32; ++lane) {
      if (ray_of[lane] >= rays.size()) continue;
      at[lane] += size_t(k);
      if (at[lane] >= rays[ray_of[lane]].size()) ray_of[lane] = kIdle, at[lane] = 0;
    }
  }
}

}  // namespace

const char* corner_layout_name(int layout) {
  switch (layout) {
    case kFloatField: return "float field (8 x 4 B)";
    case kCornerPairs: return "corner pairs (4 x 8 B, 2x memory)";
    case kCornerQuads: return "corner quads (2 x 16 B, 4x memory)";
    default: return "cell records (2 x 16 B, 8x memory)";
  }
}

RenderWarpRequests render_warp_requests(const EsdfBatchView& field, const float* poses_world_body,
                                        const DepthRenderConfig& config, int64_t envs) {
  DepthRenderConfig plain = config;
  plain.cell_memo = false;  // every sample loads its eight corners, so samples can be told apart
  // (and with no cell bounds in the params, the march is the exact one)
  const DepthRenderParams params = depth_render_params(plain, field.resolution_m, 0, 0);
  const Vec3 lo = grid_centres_low_m(field), hi = grid_centres_high_m(field);
  const int64_t images = std::min(envs, field.n_envs) * params.cameras;
  const int32_t tile_w = params.tile_width, tile_h = 32 / tile_w;  // the CUDA kernels' tiles
  const int32_t tiles_x = (params.width + tile_w - 1) / tile_w;
  const int32_t tiles_y = (params.height + tile_h - 1) / tile_h;
  const size_t n = static_cast<size_t>(images);
  using LayoutCounts = std::array<std::array<Counts, 2>, kCornerLayouts>;
  std::vector<LayoutCounts> per_image(n);
  std::vector<std::array<LayoutCounts, 2>> per_image_lanes(n);  // per refill threshold
  std::vector<int64_t> samples(n, 0), lockstep(n, 0);
  std::vector<std::array<int64_t, 2>> lanes_lockstep(n, {0, 0});
#pragma omp parallel for schedule(dynamic)
  for (int64_t image = 0; image < images; ++image) {
    const int64_t env = image / params.cameras;
    const int32_t cam = int32_t(image - env * params.cameras);
    const float* base = field.distance_m + env * field.shape.voxels();
    LoadRecorder r;
    r.watch(base, nullptr, field.shape.voxels());
    r.keep_addresses = true;
    active_recorder = &r;
    const float* q = poses_world_body + env * 7;
    const RigidTransform T = pose_from_floats(q[0], q[1], q[2], q[3], q[4], q[5], q[6]);
    const EsdfEnvField<RecordingLoad> exact = esdf_env_field<RecordingLoad>(field, env);
    auto& counts = per_image[size_t(image)];
    std::vector<std::vector<Sample>> lanes(32);
    std::vector<std::vector<Sample>> image_rays;  // every ray of the image, in the kernel's order
    std::vector<uint64_t> bytes;
    std::vector<size_t> ray_of(32), at(32);  // a tile's lanes: lane l holds lanes[l]
    for (size_t lane = 0; lane < 32; ++lane) ray_of[lane] = lane;
    for (int32_t t = 0; t < tiles_x * tiles_y; ++t) {
      const int32_t ty = t / tiles_x, tx = t - ty * tiles_x;
      size_t longest = 0;
      for (int lane = 0; lane < 32; ++lane) {
        lanes[size_t(lane)].clear();
        const int32_t u = tx * tile_w + lane % tile_w;
        const int32_t v = ty * tile_h + lane / tile_w;
        if (u >= params.width || v >= params.height) continue;  // (no ray: the lanes skip it)
        render_depth_pixel_on<RecordingLoad, RecordingByteLoad>(exact, field.shape, lo, hi, T,
                                                                params, env, cam, u, v);
        for (size_t i = 0; i + 8 <= r.addresses.size(); i += 8) {
          Sample s;
          for (size_t c = 0; c < 8; ++c)
            s[c] = uint64_t((r.addresses[i + c] - reinterpret_cast<uintptr_t>(base)) / 4);
          lanes[size_t(lane)].push_back(s);
        }
        r.addresses.clear();
        samples[size_t(image)] += int64_t(lanes[size_t(lane)].size());
        longest = std::max(longest, lanes[size_t(lane)].size());
        image_rays.push_back(lanes[size_t(lane)]);
      }
      lockstep[size_t(image)] += int64_t(longest);
      for (size_t i = 0; i < longest; ++i) {
        std::fill(at.begin(), at.end(), i);
        count_step(lanes, ray_of, at, bytes, counts);
      }
    }
    active_recorder = nullptr;
    for (size_t f = 0; f < 2; ++f)
      lanes_lockstep[size_t(image)][f] =
          count_lanes(image_rays, RenderWarpRequests::kLaneSteps, RenderWarpRequests::kRefillAt[f],
                      per_image_lanes[size_t(image)][f]);
  }
  RenderWarpRequests w;
  w.images = images;
  w.rays = images * params.width * params.height;
  if (w.rays == 0) return w;
  double s = 0, ls = 0, lls[2] = {0, 0};
  LayoutCounts sum{};
  std::array<LayoutCounts, 2> sum_lanes{};
  const auto add = [](std::array<std::array<Counts, 2>, kCornerLayouts>& to,
                      const std::array<std::array<Counts, 2>, kCornerLayouts>& from) {
    for (size_t l = 0; l < size_t(kCornerLayouts); ++l)
      for (size_t m = 0; m < 2; ++m) {
        to[l][m].requests += from[l][m].requests;
        to[l][m].lines += from[l][m].lines;
        to[l][m].sectors += from[l][m].sectors;
      }
  };
  for (size_t i = 0; i < n; ++i) {  // in image order: the same sums every run
    s += double(samples[i]), ls += double(lockstep[i]);
    add(sum, per_image[i]);
    for (size_t f = 0; f < 2; ++f) {
      lls[f] += double(lanes_lockstep[i][f]);
      add(sum_lanes[f], per_image_lanes[i][f]);
    }
  }
  const double rays = double(w.rays);
  w.samples_per_ray = s / rays;
  w.lockstep_samples_per_ray = 32.0 * ls / rays;
  for (size_t f = 0; f < 2; ++f) w.lanes_lockstep_samples_per_ray[f] = 32.0 * lls[f] / rays;
  for (int l = 0; l < kCornerLayouts; ++l)
    for (int m = 0; m < 2; ++m) {
      const Counts& c = sum[size_t(l)][size_t(m)];
      w.layout[l][m] = {double(c.requests) / rays, double(c.lines) / rays,
                        double(c.sectors) / rays};
      for (size_t f = 0; f < 2; ++f) {
        const Counts& d = sum_lanes[f][size_t(l)][size_t(m)];
        w.lanes[f][l][m] = {double(d.requests) / rays, double(d.lines) / rays,
                            double(d.sectors) / rays};
      }
    }
  return w;
}

}  // namespace aerobatch::bench
