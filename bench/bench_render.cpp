// Benchmark: the batched depth renderer over dense-forest worlds.
//
//   W1  --count envs (4096), each its own forest world (defaults, spacing 3.5), one 64x48 camera,
//       90 deg HFOV, 20 m range, at the scenario start looking at the goal: rays/s and ms per
//       batch, mean field samples ("steps") per ray, estimated bytes per ray (8 corners x 4 B per
//       sample, 1 B per bound step).
//   W2  1920x1080 frames: --w2-envs envs (16) x 1 camera in one launch; ms per frame = batch
//       time / envs.
// Each GPU stage: CUDA-event median, min and max of --reps runs after a warm-up, for the tiled
// CUDA kernel and, as the in-process baseline, the portable one-thread-per-ray body; the device's
// copy bandwidth measured in the same run gives the floor of the output writes and the time the
// corner traffic would take if every sample missed the caches. The CPU backend renders a
// sub-batch of the same worlds (same process), and the GPU images of that sub-batch are compared
// with the CPU's bit for bit (depth, status, sample counts). The bounded march (the 8-bit cell
// bounds of envs/cell_bound.h far from surfaces) runs beside the exact one on both backends, with
// its depth error against it ray by ray. Without a GPU only the CPU rows run.
// Table on stdout, JSON to --json.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench/bench_timing.h"
#include "bench/lane_lockstep.h"
#include "bench/render_footprint.h"
#include "bench/render_warp_requests.h"
#include "envs/cell_bound.h"
#include "envs/corner_quads.h"
#include "envs/families/params.h"
#include "envs/sensors/camera_pose.h"
#include "envs/sensors/depth_camera.h"
#include "envs/world_batch.h"
#include "host/buffer.h"
#include "host/cuda_check.h"
#include "host/device_info.h"
#include "host/timer.h"
#if AEROBATCH_WITH_CUDA
#include "envs/sensors/depth_texture.h"
#endif

using namespace aerobatch;

namespace {

using bench::copy_bandwidth_gbps;
using bench::Stats;
using bench::time_reps;

// One workload's images on one backend: the batch, its poses and the outputs.
struct Frames {
  WorldBatch batch;
  Buffer<float> poses, depth;
  Buffer<uint8_t> status;
  Buffer<uint16_t> samples, bound_samples;
  int64_t rays = 0;

  Frames(Backend b, const WorldSpec& spec, int64_t count, int64_t pixels_per_env)
      : batch(WorldBatch::generate(b, spec, 0, count)),
        poses(buffer_from_host(b, scenario_start_poses(batch))),
        depth(b, count * pixels_per_env),
        status(b, count * pixels_per_env),
        samples(b, count * pixels_per_env),
        bound_samples(b, count * pixels_per_env),
        rays(count * pixels_per_env) {}

  void render(const DepthRenderConfig& c, DepthKernel kernel, bool with_stats,
              const CellBoundBatchView& bound = {}, const CornerQuadBatchView& quads = {}) {
    DepthOutputs out;
    out.depth_m = depth.data();
    if (with_stats) {  // a render that is checked: poisoned first, so a pixel left out shows
      depth.fill_bytes(0xFF);
      status.fill_bytes(0xFF);
      samples.fill_bytes(0xFF);
      out.status = status.data();
      out.samples = samples.data();
      out.bound_samples = bound_samples.data();
      bound_samples.fill_bytes(0);  // the exact march writes none
    }
    render_depth(batch.backend(), batch.view(), poses.data(), c, 0, 0, out, kernel, bound, quads);
  }
};

struct RayStats {
  double mean_samples = 0, mean_bound_samples = 0, valid = 0, no_hit = 0, max_steps = 0;
};

RayStats ray_stats(const std::vector<uint8_t>& status, const std::vector<uint16_t>& samples,
                   const std::vector<uint16_t>& bound_samples = {}) {
  RayStats r;
  double s = 0, bs = 0;
  int64_t valid = 0, no_hit = 0, max_steps = 0;
  for (size_t i = 0; i < status.size(); ++i) {
    s += samples[i];
    if (!bound_samples.empty()) bs += bound_samples[i];
    valid += status[i] == kDepthValid;
    no_hit += status[i] == kDepthNoHit;
    max_steps += status[i] == kDepthMaxSteps;
  }
  const double n = double(status.size());
  r.mean_samples = s / n;
  r.mean_bound_samples = bs / n;
  r.valid = double(valid) / n;
  r.no_hit = double(no_hit) / n;
  r.max_steps = double(max_steps) / n;
  return r;
}

// What a warp of the tiled kernel waits for: the mean over its pixel tiles (tile_w x 32 / tile_w)
// of the most march steps (samples + bound strides) any ray of the tile takes, against the mean
// ray's.
struct Lockstep {
  double tile_max = 0, mean = 0;
  std::vector<bench::LaneLockstep> lanes;  // DepthKernel::kLanes' schedule, per 32 rays
};
Lockstep tile_lockstep(const std::vector<uint16_t>& samples,
                       const std::vector<uint16_t>& bound_samples, int w, int h, int tile_w) {
  Lockstep l;
  const int tile_h = 32 / tile_w;
  const int64_t px = int64_t(w) * h, images = int64_t(samples.size()) / px;
  double sum_max = 0, sum = 0;
  int64_t tiles = 0;
  const auto steps = [&](size_t i) {
    return int32_t(samples[i]) + (bound_samples.empty() ? 0 : int32_t(bound_samples[i]));
  };
  for (int64_t img = 0; img < images; ++img)
    for (int ty = 0; ty < h; ty += tile_h)
      for (int tx = 0; tx < w; tx += tile_w) {
        int32_t m = 0;
        for (int y = ty; y < std::min(h, ty + tile_h); ++y)
          for (int x = tx; x < std::min(w, tx + tile_w); ++x)
            m = std::max(m, steps(size_t(img * px + int64_t(y) * w + x)));
        sum_max += m;
        ++tiles;
      }
  for (size_t i = 0; i < samples.size(); ++i) sum += steps(i);
  l.tile_max = tiles > 0 ? sum_max / double(tiles) : 0.0;
  l.mean = samples.empty() ? 0.0 : sum / double(samples.size());
  // the rays in the lanes kernel's order: tile by tile, a tile's in its lanes' order. A hit's
  // probes and bisections count as march steps here, though the kernel takes them in the round
  // that finds the hit: the simulated lanes are a little too good
  std::vector<int32_t> order;
  order.reserve(samples.size());
  for (int64_t img = 0; img < images; ++img)
    for (int ty = 0; ty < h; ty += 4)
      for (int tx = 0; tx < w; tx += 8)
        for (int y = ty; y < std::min(h, ty + 4); ++y)
          for (int x = tx; x < std::min(w, tx + 8); ++x)
            order.push_back(steps(size_t(img * px + int64_t(y) * w + x)));
  for (int32_t k : {1, 2, 4}) l.lanes.push_back(bench::simulate_refilling_lanes(order, k));
  return l;
}

// A mode (fast, bounded) against the exact mode, ray by ray: rays whose status differs, and the
// absolute depth difference over rays valid in both (mean, 99th percentile, largest).
struct FastError {
  double status_differs = 0, mean_abs_m = 0, p99_abs_m = 0, max_abs_m = 0;
  int64_t both_valid = 0;
};

FastError fast_error(const std::vector<float>& exact_depth,
                     const std::vector<uint8_t>& exact_status, const std::vector<float>& fast_depth,
                     const std::vector<uint8_t>& fast_status) {
  FastError e;
  std::vector<float> diffs;
  int64_t differs = 0;
  double sum = 0;
  for (size_t i = 0; i < exact_status.size(); ++i) {
    if (exact_status[i] != fast_status[i]) {
      ++differs;
      continue;
    }
    if (exact_status[i] != kDepthValid) continue;
    const float d = std::fabs(fast_depth[i] - exact_depth[i]);
    diffs.push_back(d);
    sum += d;
    if (d > e.max_abs_m) e.max_abs_m = d;
  }
  e.status_differs = double(differs) / double(exact_status.size());
  e.both_valid = int64_t(diffs.size());
  if (!diffs.empty()) {
    e.mean_abs_m = sum / double(diffs.size());
    const size_t k = size_t(0.99 * double(diffs.size() - 1));
    std::nth_element(diffs.begin(), diffs.begin() + k, diffs.end());
    e.p99_abs_m = diffs[k];
  }
  return e;
}

template <class T>
bool same_prefix(const std::vector<T>& a, const std::vector<T>& b, size_t n) {
  return a.size() >= n && b.size() >= n && std::memcmp(a.data(), b.data(), n * sizeof(T)) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_render: batched depth rendering over dense-forest worlds"};
  int64_t count = 4096, cpu_count = 32, w2_envs = 16, w2_cpu_envs = 1;
  int reps = 20, width = 64, height = 48, w2_width = 1920, w2_height = 1080;
  double hfov = 90.0, max_range = 20.0;
  std::string family = "forest", json_path = "bench_render.json";
  std::vector<std::string> params;
  float bound_quantum = 1.0f / 16.0f;
  // bounded forms, SWITCH[:solve] in voxels: the default (cells that touch an obstacle solved),
  // the same marched through those cells, and a wider band of exact samples
  std::vector<std::string> bounded_forms = {"0.25:solve", "0.25", "1"};
  bool bounded = true;
  app.add_option("--count", count, "W1 envs on the GPU (default 4096)");
  app.add_option("--cpu-count", cpu_count, "W1 envs for the CPU baseline (default 32)");
  app.add_option("--width", width, "W1 image width (default 64)");
  app.add_option("--height", height, "W1 image height (default 48)");
  app.add_option("--hfov", hfov, "horizontal field of view, degrees (default 90)");
  app.add_option("--max-range", max_range, "metres (default 20)");
  app.add_option("--w2-envs", w2_envs, "W2 envs rendered in one launch (default 16)");
  app.add_option("--w2-cpu-envs", w2_cpu_envs, "W2 envs for the CPU baseline (default 1; 0 skips)");
  app.add_option("--w2-width", w2_width, "W2 frame width (default 1920)");
  app.add_option("--w2-height", w2_height, "W2 frame height (default 1080)");
  app.add_option("--reps", reps, "timed repetitions per GPU stage (default 20)");
  app.add_option("--family", family, "world family (default forest)");
  app.add_option("--param", params, "family parameters NAME=VALUE");
  app.add_option("--bound-quantum", bound_quantum,
                 "bounded march: code quantum, voxels (default 1/16)");
  app.add_option("--bounded-forms", bounded_forms,
                 "bounded march rows, SWITCH[:solve] (switch in voxels; solve: solve for the "
                 "crossing in cells that touch an obstacle); default 0.25:solve 0.25 1");
  app.add_flag("!--no-bounded", bounded, "skip the bounded march rows");
  app.add_option("--json", json_path, "JSON output (default bench_render.json)");
  CLI11_PARSE(app, argc, argv);

  WorldSpec spec;
  spec.family = parse_family(family);
  spec.seed = 1;
  for (const std::string& p : params) set_family_param(spec, p);
  validate_world_spec(spec);
  const DeviceInfo dev = device_info();
  const bool gpu = dev.present;
  nlohmann::json out;
  out["device"] = gpu ? dev.name : "none";
  out["workload"] = {{"family", family},
                     {"params", params},
                     {"dims", {spec.shape.nx, spec.shape.ny, spec.shape.nz}},
                     {"w1", {{"envs", count}, {"width", width}, {"height", height}}},
                     {"w2", {{"envs", w2_envs}, {"width", w2_width}, {"height", w2_height}}},
                     {"hfov_deg", hfov},
                     {"max_range_m", max_range}};
  std::printf("bench_render: %s worlds of %d x %d x %d at %g m; device: %s\n", family.c_str(),
              spec.shape.nx, spec.shape.ny, spec.shape.nz, double(spec.resolution_m),
              gpu ? dev.name.c_str() : "none (CPU rows only)");
  const double bw = gpu ? copy_bandwidth_gbps(reps) : 0.0;
  out["copy_bandwidth_gbps"] = bw;
  if (gpu) std::printf("copy bandwidth (read + write): %.0f GB/s\n", bw);
  std::printf("%-36s %9s %9s %9s %10s %9s %9s %9s %10s %9s\n", "stage", "median ms", "min ms",
              "max ms", "M rays/s", "ms/frame", "samp/ray", "bnd/ray", "B/ray", "x floor");

  int rc = 0;
  const auto row = [&](const std::string& name, const Stats& st, double rays, double frames,
                       const RayStats& rs) {
    const double bytes_per_ray = 32.0 * rs.mean_samples + rs.mean_bound_samples;
    // floor: the 4 B per ray the image must write; "if uncached": all corner reads from DRAM
    const double floor_ms = bw > 0 ? rays * 4.0 / (bw * 1e6) : 0.0;
    const double uncached_ms = bw > 0 ? rays * (bytes_per_ray + 4.0) / (bw * 1e6) : 0.0;
    std::printf("%-36s %9.3f %9.3f %9.3f %10.1f %9.3f %9.1f %9.1f %10.0f %9.1f\n", name.c_str(),
                st.median_ms, st.min_ms, st.max_ms, rays / (st.median_ms * 1e3),
                st.median_ms / frames, rs.mean_samples, rs.mean_bound_samples, bytes_per_ray,
                floor_ms > 0 ? st.median_ms / floor_ms : 0.0);
    out["stages"][name] = {{"median_ms", st.median_ms},
                           {"min_ms", st.min_ms},
                           {"max_ms", st.max_ms},
                           {"rays", rays},
                           {"mrays_per_s", rays / (st.median_ms * 1e3)},
                           {"ms_per_frame", st.median_ms / frames},
                           {"mean_samples_per_ray", rs.mean_samples},
                           {"mean_bound_samples_per_ray", rs.mean_bound_samples},
                           {"corner_bytes_per_ray", bytes_per_ray},
                           {"valid_fraction", rs.valid},
                           {"no_hit_fraction", rs.no_hit},
                           {"max_steps_fraction", rs.max_steps},
                           {"output_floor_ms", floor_ms},
                           {"ratio_to_output_floor", floor_ms > 0 ? st.median_ms / floor_ms : 0.0},
                           {"uncached_corner_traffic_ms", uncached_ms}};
  };

  struct Workload {
    std::string name;
    int64_t gpu_envs, cpu_envs;
    int w, h;
  };
  const std::vector<Workload> workloads = {{"W1", count, cpu_count, width, height},
                                           {"W2", w2_envs, w2_cpu_envs, w2_width, w2_height}};
  // the bounded march against the exact images of the same frames: error, and its own bits kept
  struct Bounded {
    std::vector<float> depth;
    std::vector<uint8_t> status;
    std::vector<uint16_t> samples, bound_samples;
  };
  struct BoundedForm {
    float switch_voxels;
    bool solve;
  };
  std::vector<BoundedForm> forms;
  for (const std::string& text : bounded_forms) {
    const size_t colon = text.find(':');
    const std::string rest = colon == std::string::npos ? "" : text.substr(colon + 1);
    char* end = nullptr;
    const float sw = std::strtof(text.c_str(), &end);
    if (end != text.c_str() + (colon == std::string::npos ? text.size() : colon) || !(sw > 0.0f) ||
        (!rest.empty() && rest != "solve")) {
      std::fprintf(stderr, "error: --bounded-forms: got %s; allowed: SWITCH or SWITCH:solve\n",
                   text.c_str());
      return 2;
    }
    forms.push_back({sw, rest == "solve"});
  }
  // the cell-slope stride's images against the exact march's of the same frames
  const auto slope_error = [&](const std::string& wl_name, const char* where,
                               const std::vector<float>& exact_depth,
                               const std::vector<uint8_t>& exact_status, const Bounded& r) {
    const FastError e = fast_error(exact_depth, exact_status, r.depth, r.status);
    std::printf(
        "%s cell slope vs plain stride (%s): status differs on %.4f%% of rays; |depth diff| over "
        "%lld rays valid in both: mean %.2e m, p99 %.2e m, max %.2e m\n",
        wl_name.c_str(), where, 100.0 * e.status_differs, static_cast<long long>(e.both_valid),
        e.mean_abs_m, e.p99_abs_m, e.max_abs_m);
    out[wl_name][std::string("cell_slope_") + where] = {{"status_differs", e.status_differs},
                                                        {"both_valid", e.both_valid},
                                                        {"mean_abs_m", e.mean_abs_m},
                                                        {"p99_abs_m", e.p99_abs_m},
                                                        {"max_abs_m", e.max_abs_m}};
  };
  const auto run_bounded = [&](Frames& f, DepthRenderConfig c, BoundedForm form, DepthKernel kernel,
                               std::string name, const std::string& wl_name,
                               const std::vector<float>& exact_depth,
                               const std::vector<uint8_t>& exact_status, int n_reps,
                               double frames) {
    const Backend b = f.batch.backend();
    c.bound_switch_voxels = form.switch_voxels;
    c.solve_surface_cells = form.solve;
    char tag[48];
    std::snprintf(tag, sizeof tag, "switch %g%s", double(form.switch_voxels),
                  form.solve ? " solved" : "");
    name += std::string(" ") + tag;
    const auto t0 = std::chrono::steady_clock::now();
    const CellBounds bounds(b, f.batch.view(), bound_quantum);
    const double build_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    f.depth.fill_bytes(0xFF);
    f.status.fill_bytes(0xFF);
    f.samples.fill_bytes(0xFF);
    f.render(c, kernel, true, bounds.view());
    Bounded r{f.depth.to_host(), f.status.to_host(), f.samples.to_host(),
              f.bound_samples.to_host()};
    const RayStats rs = ray_stats(r.status, r.samples, r.bound_samples);
    const Stats st = time_reps(b, n_reps, [&] { f.render(c, kernel, false, bounds.view()); });
    row(name, st, double(f.rays), frames, rs);
    if (b == Backend::kCpu) {
      const int64_t px = int64_t(f.rays) / int64_t(frames);
      const int w = c.cameras[0].intrinsics.width, h = int(px / w);
      const Lockstep l = tile_lockstep(r.samples, r.bound_samples, w, h, c.tile_width);
      std::printf(
          "%s bounded (%s) lockstep: %.1f steps for the longest ray of a %d x %d tile, "
          "%.2fx the mean %.1f\n",
          wl_name.c_str(), tag, l.tile_max, c.tile_width, 32 / c.tile_width, l.tile_max / l.mean,
          l.mean);
    }
    const FastError e = fast_error(exact_depth, exact_status, r.depth, r.status);
    std::printf(
        "%s bounded (%s) vs exact (%s): codes %.1f MB built in %.1f ms; status differs on %.4f%% "
        "of "
        "rays; |depth diff| over %lld rays valid in both: mean %.2e m, p99 %.2e m, max %.2e m\n",
        wl_name.c_str(), tag, backend_name(b), double(bounds.codes().bytes()) / 1e6, build_ms,
        100.0 * e.status_differs, static_cast<long long>(e.both_valid), e.mean_abs_m, e.p99_abs_m,
        e.max_abs_m);
    out[wl_name][std::string("bounded_") + backend_name(b) + " " + tag] = {
        {"codes_bytes", bounds.codes().bytes()},
        {"build_ms", build_ms},
        {"status_differs", e.status_differs},
        {"both_valid", e.both_valid},
        {"mean_abs_m", e.mean_abs_m},
        {"p99_abs_m", e.p99_abs_m},
        {"max_abs_m", e.max_abs_m}};
    return r;
  };

  // Bytes a ray asks for and the distinct sectors an image touches (bench/render_footprint.h);
  // with a GPU, those sectors for the GPU's images at copy bandwidth: the DRAM floor of the march
  // for a cache that holds one image's working set.
  // The exact march's requests to L1 warp by warp, in three layouts of the corners
  // (bench/render_warp_requests.h), and the time they take the GPU's rays at one line a cycle
  // per SM (an H100's 132 SMs where no GPU is present), per GHz of SM clock.
  const auto warp_requests = [&](const std::string& name, const Frames& f,
                                 const DepthRenderConfig& c, int64_t envs, double gpu_rays) {
    const bench::RenderWarpRequests w =
        bench::render_warp_requests(f.batch.view(), f.poses.data(), c, envs);
    const int sms = dev.present ? dev.multiprocessors : 132;
    std::printf(
        "%s warp requests (%lld images replayed, warps of %d x %d rays): %.1f samples a "
        "ray, %.1f in lockstep\n",
        name.c_str(), static_cast<long long>(w.images), c.tile_width, 32 / c.tile_width,
        w.samples_per_ray, w.lockstep_samples_per_ray);
    // a row and a JSON entry (under j) per layout, memo or not
    const auto layout_rows = [&](const bench::WarpRequests(&t)[bench::kCornerLayouts][2],
                                 const std::string& prefix, nlohmann::json& j) {
      for (int l = 0; l < bench::kCornerLayouts; ++l)
        for (int m = 0; m < 2; ++m) {
          const bench::WarpRequests& r = t[l][m];
          const double ms_ghz = r.lines_per_ray * gpu_rays / (double(sms) * 1e6);
          std::printf(
              "  %-36s %-9s %6.1f requests %6.1f lines %6.1f sectors a ray; "
              "%.2f ms at 1 GHz on %d SMs\n",
              (prefix + bench::corner_layout_name(l)).c_str(), m ? "memo" : "no memo",
              r.requests_per_ray, r.lines_per_ray, r.sectors_per_ray, ms_ghz, sms);
          j[std::to_string(l) + (m ? "_memo" : "_plain")] = {
              {"layout", bench::corner_layout_name(l)},
              {"memo", m != 0},
              {"requests_per_ray", r.requests_per_ray},
              {"lines_per_ray", r.lines_per_ray},
              {"sectors_per_ray", r.sectors_per_ray},
              {"ms_at_1ghz", ms_ghz},
              {"sms", sms}};
        }
    };
    layout_rows(w.layout, "", out["warp_requests"][name]);
    out["warp_requests"][name]["samples_per_ray"] = w.samples_per_ray;
    out["warp_requests"][name]["lockstep_samples_per_ray"] = w.lockstep_samples_per_ray;
    for (int form = 0; form < 2; ++form) {
      const int at = bench::RenderWarpRequests::kRefillAt[form];
      nlohmann::json& j = out["warp_requests"][name]["lanes_refill_at_" + std::to_string(at)];
      std::printf(
          "%s warp requests, lanes that refill (%d samples a round, once %d lanes wait): %.1f in "
          "lockstep\n",
          name.c_str(), bench::RenderWarpRequests::kLaneSteps, at,
          w.lanes_lockstep_samples_per_ray[form]);
      layout_rows(w.lanes[form], "lanes, ", j);
      j["lockstep_samples_per_ray"] = w.lanes_lockstep_samples_per_ray[form];
    }
  };

  const auto footprint = [&](const std::string& name, const Frames& f, const DepthRenderConfig& c,
                             const CellBoundBatchView& bound, int64_t envs, int64_t gpu_images) {
    const bench::RenderFootprint fp =
        bench::render_footprint(f.batch.view(), f.poses.data(), c, bound, envs);
    const double sector_bytes = 32.0 * (fp.float_sectors_per_image + fp.code_sectors_per_image);
    const double rays_per_image = double(fp.rays) / double(std::max<int64_t>(fp.images, 1));
    const double floor_ms = bw > 0 ? double(gpu_images) * sector_bytes / (bw * 1e6) : 0.0;
    std::printf(
        "%s footprint (%lld images replayed): requested %.0f B/ray of corners + %.1f B/ray of "
        "codes; %.1f sectors a ray alone; distinct sectors %.0f KB an image (%.1f B/ray)",
        name.c_str(), static_cast<long long>(fp.images), fp.float_bytes_per_ray,
        fp.code_bytes_per_ray, fp.sectors_per_ray, sector_bytes / 1024.0,
        sector_bytes / rays_per_image);
    if (floor_ms > 0)
      std::printf("; %lld images from DRAM: %.3f ms", static_cast<long long>(gpu_images), floor_ms);
    std::printf("\n");
    out["footprint"][name] = {{"images_replayed", fp.images},
                              {"requested_corner_bytes_per_ray", fp.float_bytes_per_ray},
                              {"requested_code_bytes_per_ray", fp.code_bytes_per_ray},
                              {"sectors_per_ray_alone", fp.sectors_per_ray},
                              {"float_sectors_per_image", fp.float_sectors_per_image},
                              {"code_sectors_per_image", fp.code_sectors_per_image},
                              {"sector_bytes_per_ray", sector_bytes / rays_per_image},
                              {"gpu_images", gpu_images},
                              {"dram_floor_ms", floor_ms}};
  };

  for (const Workload& wl : workloads) {
    DepthRenderConfig c =
        single_camera_config(pinhole_from_hfov(wl.w, wl.h, hfov), 0.0f, float(max_range));
    const int64_t px = int64_t(wl.w) * wl.h;
    const std::string size = std::to_string(wl.w) + "x" + std::to_string(wl.h);
    std::vector<float> gpu_depth;
    std::vector<uint8_t> gpu_status;
    std::vector<uint16_t> gpu_samples;
    std::vector<Bounded> gpu_bounded;  // per switch
    Bounded gpu_slope;                 // the tiled kernel with the cell-slope stride
    if (gpu && wl.gpu_envs > 0) {
      Frames f(Backend::kCuda, spec, wl.gpu_envs, px);
      f.render(c, DepthKernel::kTiled, true);
      gpu_depth = f.depth.to_host();
      gpu_status = f.status.to_host();
      gpu_samples = f.samples.to_host();
      const RayStats rs = ray_stats(gpu_status, gpu_samples);
      const Stats tiled =
          time_reps(Backend::kCuda, reps, [&] { f.render(c, DepthKernel::kTiled, false); });
      row(wl.name + " gpu tiled " + std::to_string(wl.gpu_envs) + "x" + size, tiled, double(f.rays),
          double(wl.gpu_envs), rs);
      const Stats chunked =
          time_reps(Backend::kCuda, reps, [&] { f.render(c, DepthKernel::kChunked, false); });
      row(wl.name + " gpu chunked " + std::to_string(wl.gpu_envs) + "x" + size, chunked,
          double(f.rays), double(wl.gpu_envs), rs);
      // the frames' current images against the tiled kernel's, bit for bit
      const auto same_as_tiled = [&] {
        return same_prefix(gpu_depth, f.depth.to_host(), gpu_depth.size()) &&
               same_prefix(gpu_status, f.status.to_host(), gpu_status.size()) &&
               same_prefix(gpu_samples, f.samples.to_host(), gpu_samples.size());
      };
      const auto check_same_as_tiled = [&](const char* key, const char* what) {
        const bool same = same_as_tiled();
        out[wl.name][key] = same;
        std::printf("%s %s bitwise on all %lld rays: %s\n", wl.name.c_str(), what,
                    static_cast<long long>(f.rays), same ? "yes" : "NO");
        if (!same) rc = 1;
      };
      f.render(c, DepthKernel::kChunked, true);
      check_same_as_tiled("chunked_equals_tiled", "chunked == tiled");
      // lanes that refill (DepthKernel::kLanes): rounds of 1, 2 (the default) and 4 steps
      // refilled at once, and rounds of 2 refilled once 16 lanes wait
      for (const auto& [steps, refill_at] :
           std::vector<std::pair<int32_t, int32_t>>{{1, 1}, {2, 1}, {4, 1}, {2, 16}}) {
        DepthRenderConfig lc = c;
        lc.lane_steps = steps;
        lc.lane_refill_at = refill_at;
        const Stats st =
            time_reps(Backend::kCuda, reps, [&] { f.render(lc, DepthKernel::kLanes, false); });
        const std::string form =
            std::to_string(steps) + " steps a round, refill at " + std::to_string(refill_at);
        row(wl.name + " gpu lanes, " + form + " " + std::to_string(wl.gpu_envs) + "x" + size, st,
            double(f.rays), double(wl.gpu_envs), rs);
        f.render(lc, DepthKernel::kLanes, true);
        const std::string key =
            "lanes_" + std::to_string(steps) + "_" + std::to_string(refill_at) + "_equals_tiled";
        check_same_as_tiled(key.c_str(), "lanes == tiled");
      }
      // the exact march through its one-cell memo (DepthRenderConfig::cell_memo): same bits
      {
        DepthRenderConfig memo = c;
        memo.cell_memo = true;
        const Stats st =
            time_reps(Backend::kCuda, reps, [&] { f.render(memo, DepthKernel::kTiled, false); });
        row(wl.name + " gpu tiled, cell memo " + std::to_string(wl.gpu_envs) + "x" + size, st,
            double(f.rays), double(wl.gpu_envs), rs);
        f.render(memo, DepthKernel::kTiled, true);
        check_same_as_tiled("memo_equals_tiled", "tiled with the memo == tiled");
      }
      // other tile shapes (DepthRenderConfig::tile_width): which rays march together, the same
      // bits; tiled, and chunked for the narrow ones
      for (const auto& [kernel, tile_width] :
           std::vector<std::pair<DepthKernel, int32_t>>{{DepthKernel::kTiled, 16},
                                                        {DepthKernel::kTiled, 8},
                                                        {DepthKernel::kTiled, 2},
                                                        {DepthKernel::kTiled, 1},
                                                        {DepthKernel::kChunked, 8},
                                                        {DepthKernel::kChunked, 2}}) {
        DepthRenderConfig tc = c;
        tc.tile_width = tile_width;
        const Stats st = time_reps(Backend::kCuda, reps, [&] { f.render(tc, kernel, false); });
        const bool is_tiled = kernel == DepthKernel::kTiled;
        const std::string shape =
            std::to_string(tile_width) + " x " + std::to_string(32 / tile_width);
        row(wl.name + " gpu " + (is_tiled ? "tiled" : "chunked") + ", tiles " + shape + " " +
                std::to_string(wl.gpu_envs) + "x" + size,
            st, double(f.rays), double(wl.gpu_envs), rs);
        f.render(tc, kernel, true);
        const std::string key = std::string(is_tiled ? "tiled" : "chunked") + "_tiles_" +
                                std::to_string(tile_width) + "_equals_tiled";
        check_same_as_tiled(key.c_str(), (std::string(is_tiled ? "tiled" : "chunked") + ", tiles " +
                                          shape + " == tiled")
                                             .c_str());
      }
      // the tiled kernel compiled for k resident blocks an SM (DepthRenderConfig::blocks_per_sm,
      // a register budget): the same bits
      for (const int32_t k : {0, 8, 10}) {
        DepthRenderConfig bc = c;
        bc.blocks_per_sm = k;
        const Stats st =
            time_reps(Backend::kCuda, reps, [&] { f.render(bc, DepthKernel::kTiled, false); });
        row(wl.name + " gpu tiled, " +
                (k ? std::to_string(k) + " blocks an SM " : "as ptxas chooses ") +
                std::to_string(wl.gpu_envs) + "x" + size,
            st, double(f.rays), double(wl.gpu_envs), rs);
        f.render(bc, DepthKernel::kTiled, true);
        const std::string key = "tiled_" + std::to_string(k) + "_blocks_equals_tiled";
        check_same_as_tiled(key.c_str(), "tiled compiled for k blocks an SM == tiled");
        if (k == 0) {  // the chunked kernel without its register budget
          const Stats sc =
              time_reps(Backend::kCuda, reps, [&] { f.render(bc, DepthKernel::kChunked, false); });
          row(wl.name + " gpu chunked, as ptxas chooses " + std::to_string(wl.gpu_envs) + "x" +
                  size,
              sc, double(f.rays), double(wl.gpu_envs), rs);
          f.render(bc, DepthKernel::kChunked, true);
          check_same_as_tiled("chunked_0_blocks_equals_tiled", "chunked as ptxas chooses == tiled");
        }
      }
      // the exact march on corner quads (envs/corner_quads.h: 4x the field's memory, built
      // once and timed on the host clock), with and without the memo: same bits
      {
        const auto t0 = std::chrono::steady_clock::now();
        const CornerQuads quads(Backend::kCuda, f.batch.view());
        const double build_ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        std::printf("%s corner quads: %.1f MB built in %.1f ms\n", wl.name.c_str(),
                    double(quads.quads().bytes()) / 1e6, build_ms);
        out[wl.name]["corner_quads"] = {{"bytes", quads.quads().bytes()}, {"build_ms", build_ms}};
        for (const bool memo : {true, false}) {
          DepthRenderConfig cq = c;
          cq.cell_memo = memo;
          const Stats st = time_reps(Backend::kCuda, reps, [&] {
            f.render(cq, DepthKernel::kTiled, false, {}, quads.view());
          });
          row(wl.name + " gpu tiled, corner quads" + (memo ? ", memo" : "") + " " +
                  std::to_string(wl.gpu_envs) + "x" + size,
              st, double(f.rays), double(wl.gpu_envs), rs);
          f.render(cq, DepthKernel::kTiled, true, {}, quads.view());
          check_same_as_tiled(memo ? "quads_memo_equals_tiled" : "quads_equals_tiled",
                              memo ? "tiled on corner quads with the memo == tiled"
                                   : "tiled on corner quads == tiled");
        }
        // both: lanes that refill on corner quads
        const Stats st = time_reps(Backend::kCuda, reps, [&] {
          f.render(c, DepthKernel::kLanes, false, {}, quads.view());
        });
        row(wl.name + " gpu lanes, corner quads " + std::to_string(wl.gpu_envs) + "x" + size, st,
            double(f.rays), double(wl.gpu_envs), rs);
        f.render(c, DepthKernel::kLanes, true, {}, quads.view());
        check_same_as_tiled("lanes_quads_equals_tiled", "lanes on corner quads == tiled");
      }
#if AEROBATCH_WITH_CUDA
      // the fast mode: the atlas built once (timed on the host clock), then renders
      for (const TexturePrecision prec : {TexturePrecision::kFloat, TexturePrecision::kHalf}) {
        const char* pname = prec == TexturePrecision::kHalf ? "half" : "float";
        const auto t0 = std::chrono::steady_clock::now();
        const EsdfTexture atlas(f.batch.view(), prec);
        const double build_ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        DepthOutputs fo{f.depth.data(), f.status.data(), f.samples.data()};
        f.depth.fill_bytes(0xFF);
        f.status.fill_bytes(0xFF);
        render_depth_fast(atlas, f.poses.data(), c, 0, 0, fo);
        const std::vector<float> fd = f.depth.to_host();
        const std::vector<uint8_t> fs = f.status.to_host();
        const RayStats frs = ray_stats(fs, f.samples.to_host());
        const Stats fast = time_reps(Backend::kCuda, reps, [&] {
          render_depth_fast(atlas, f.poses.data(), c, 0, 0, DepthOutputs{f.depth.data()});
        });
        row(wl.name + " gpu fast texture " + pname + " " + std::to_string(wl.gpu_envs) + "x" + size,
            fast, double(f.rays), double(wl.gpu_envs), frs);
        const FastError fe = fast_error(gpu_depth, gpu_status, fd, fs);
        std::printf(
            "%s fast %s vs exact: atlas %.1f MB built in %.1f ms; status differs on %.4f%% "
            "of rays; |depth diff| over %lld rays valid in both: mean %.2e m, p99 %.2e m, "
            "max %.2e m\n",
            wl.name.c_str(), pname, double(atlas.bytes()) / 1e6, build_ms,
            100.0 * fe.status_differs, static_cast<long long>(fe.both_valid), fe.mean_abs_m,
            fe.p99_abs_m, fe.max_abs_m);
        out[wl.name]["fast_" + std::string(pname)] = {{"atlas_bytes", atlas.bytes()},
                                                      {"atlas_build_ms", build_ms},
                                                      {"status_differs", fe.status_differs},
                                                      {"both_valid", fe.both_valid},
                                                      {"mean_abs_m", fe.mean_abs_m},
                                                      {"p99_abs_m", fe.p99_abs_m},
                                                      {"max_abs_m", fe.max_abs_m}};
      }
#endif
      const Stats portable =
          time_reps(Backend::kCuda, reps, [&] { f.render(c, DepthKernel::kPortable, false); });
      row(wl.name + " gpu portable " + std::to_string(wl.gpu_envs) + "x" + size, portable,
          double(f.rays), double(wl.gpu_envs), rs);
      f.render(c, DepthKernel::kPortable, true);
      check_same_as_tiled("tiled_equals_portable", "tiled == portable");
      {  // the cell-slope stride: fewer samples, other sample points, so depths within the bracket
        DepthRenderConfig cs = c;
        cs.cell_slope = true;
        f.depth.fill_bytes(0xFF);
        f.status.fill_bytes(0xFF);
        f.samples.fill_bytes(0xFF);
        f.render(cs, DepthKernel::kTiled, true);
        gpu_slope = Bounded{f.depth.to_host(), f.status.to_host(), f.samples.to_host(), {}};
        const RayStats srs = ray_stats(gpu_slope.status, gpu_slope.samples);
        const Stats st =
            time_reps(Backend::kCuda, reps, [&] { f.render(cs, DepthKernel::kTiled, false); });
        row(wl.name + " gpu tiled, cell slope " + std::to_string(wl.gpu_envs) + "x" + size, st,
            double(f.rays), double(wl.gpu_envs), srs);
        slope_error(wl.name, "gpu", gpu_depth, gpu_status, gpu_slope);
      }
      for (const BoundedForm& form : bounded ? forms : std::vector<BoundedForm>{})
        gpu_bounded.push_back(
            run_bounded(f, c, form, DepthKernel::kTiled,
                        wl.name + " gpu tiled bounded " + std::to_string(wl.gpu_envs) + "x" + size,
                        wl.name, gpu_depth, gpu_status, reps, double(wl.gpu_envs)));
    }
    if (wl.cpu_envs > 0) {
      Frames f(Backend::kCpu, spec, wl.cpu_envs, px);
      f.render(c, DepthKernel::kPortable, true);
      const std::vector<float> cpu_depth = f.depth.to_host();
      const std::vector<uint8_t> cpu_status = f.status.to_host();
      const std::vector<uint16_t> cpu_samples = f.samples.to_host();
      const RayStats rs = ray_stats(cpu_status, cpu_samples);
      const int cpu_reps = std::max(3, reps / 4);
      const Stats cpu =
          time_reps(Backend::kCpu, cpu_reps, [&] { f.render(c, DepthKernel::kPortable, false); });
      row(wl.name + " cpu " + std::to_string(wl.cpu_envs) + "x" + size, cpu, double(f.rays),
          double(wl.cpu_envs), rs);
      {
        const Lockstep l = tile_lockstep(cpu_samples, {}, wl.w, wl.h, c.tile_width);
        std::printf(
            "%s exact lockstep: %.1f steps for the longest ray of a %d x %d tile, %.2fx the "
            "mean %.1f\n",
            wl.name.c_str(), l.tile_max, c.tile_width, 32 / c.tile_width, l.tile_max / l.mean,
            l.mean);
        out[wl.name]["exact_tile_lockstep"] = {{"tile_max_steps", l.tile_max}, {"mean", l.mean}};
        for (const bench::LaneLockstep& t : l.lanes) {
          std::printf(
              "%s exact lockstep, lanes refilled, %d steps a round: %.1f steps and %.1f rounds "
              "per 32 rays, %.2fx the mean\n",
              wl.name.c_str(), t.steps_a_round, t.lockstep_steps, t.rounds,
              t.lockstep_steps / l.mean);
          out[wl.name]["exact_lanes_lockstep_" + std::to_string(t.steps_a_round)] = {
              {"steps", t.lockstep_steps}, {"rounds", t.rounds}};
        }
      }
      {
        DepthRenderConfig memo = c;
        memo.cell_memo = true;
        const Stats st = time_reps(Backend::kCpu, cpu_reps,
                                   [&] { f.render(memo, DepthKernel::kPortable, false); });
        row(wl.name + " cpu, cell memo " + std::to_string(wl.cpu_envs) + "x" + size, st,
            double(f.rays), double(wl.cpu_envs), rs);
        f.render(memo, DepthKernel::kPortable, true);
        const size_t n = size_t(f.rays);
        const bool same = same_prefix(f.depth.to_host(), cpu_depth, n) &&
                          same_prefix(f.status.to_host(), cpu_status, n) &&
                          same_prefix(f.samples.to_host(), cpu_samples, n);
        out[wl.name]["cpu_memo_equals_plain"] = same;
        std::printf("%s cpu with the memo == without it bitwise: %s\n", wl.name.c_str(),
                    same ? "yes" : "NO");
        if (!same) rc = 1;
      }
      {  // the cell-slope stride on the CPU, and the GPU's bits against it
        DepthRenderConfig cs = c;
        cs.cell_slope = true;
        f.render(cs, DepthKernel::kPortable, true);
        const Bounded cb{f.depth.to_host(), f.status.to_host(), f.samples.to_host(), {}};
        const Stats st = time_reps(Backend::kCpu, cpu_reps,
                                   [&] { f.render(cs, DepthKernel::kPortable, false); });
        row(wl.name + " cpu, cell slope " + std::to_string(wl.cpu_envs) + "x" + size, st,
            double(f.rays), double(wl.cpu_envs), ray_stats(cb.status, cb.samples));
        const Lockstep l = tile_lockstep(cb.samples, {}, wl.w, wl.h, c.tile_width);
        std::printf(
            "%s cell slope lockstep: %.1f steps for the longest ray of a %d x %d tile, "
            "%.2fx the mean %.1f\n",
            wl.name.c_str(), l.tile_max, c.tile_width, 32 / c.tile_width, l.tile_max / l.mean,
            l.mean);
        slope_error(wl.name, "cpu", cpu_depth, cpu_status, cb);
        if (!gpu_slope.depth.empty()) {
          const size_t n = size_t(f.rays);
          const bool same = same_prefix(cb.depth, gpu_slope.depth, n) &&
                            same_prefix(cb.status, gpu_slope.status, n) &&
                            same_prefix(cb.samples, gpu_slope.samples, n);
          out[wl.name]["cell_slope_gpu_equals_cpu"] = same;
          std::printf("%s cell slope gpu == cpu bitwise on the first %lld envs: %s\n",
                      wl.name.c_str(), static_cast<long long>(wl.cpu_envs), same ? "yes" : "NO");
          if (!same) rc = 1;
        }
      }
      if (!gpu_depth.empty()) {
        const size_t n = size_t(f.rays);
        const bool same = same_prefix(cpu_depth, gpu_depth, n) &&
                          same_prefix(cpu_status, gpu_status, n) &&
                          same_prefix(cpu_samples, gpu_samples, n);
        out[wl.name]["gpu_equals_cpu"] = same;
        std::printf("%s gpu == cpu bitwise on the first %lld envs: %s\n", wl.name.c_str(),
                    static_cast<long long>(wl.cpu_envs), same ? "yes" : "NO");
        if (!same) rc = 1;
      }
      // the memory each march asks for, replayed on the CPU over its envs (fewer for W2)
      const int64_t fp_envs = std::min<int64_t>(wl.cpu_envs, px > 100000 ? 1 : 32);
      footprint(wl.name + " exact", f, c, {}, fp_envs, wl.gpu_envs);
      {
        DepthRenderConfig memo = c;
        memo.cell_memo = true;
        footprint(wl.name + " exact, cell memo", f, memo, {}, fp_envs, wl.gpu_envs);
      }
      warp_requests(
          wl.name, f, c, fp_envs,
          double(wl.gpu_envs) * double(f.rays) / double(std::max<int64_t>(wl.cpu_envs, 1)));
      for (const BoundedForm& form : bounded ? forms : std::vector<BoundedForm>{}) {
        DepthRenderConfig cf = c;
        cf.bound_switch_voxels = form.switch_voxels;
        cf.solve_surface_cells = form.solve;
        const CellBounds bounds(Backend::kCpu, f.batch.view(), bound_quantum);
        char tag[48];
        std::snprintf(tag, sizeof tag, " bounded switch %g%s", double(form.switch_voxels),
                      form.solve ? " solved" : "");
        footprint(wl.name + tag, f, cf, bounds.view(), fp_envs, wl.gpu_envs);
      }
      for (size_t k = 0; bounded && k < forms.size(); ++k) {
        const Bounded cb =
            run_bounded(f, c, forms[k], DepthKernel::kPortable,
                        wl.name + " cpu bounded " + std::to_string(wl.cpu_envs) + "x" + size,
                        wl.name, cpu_depth, cpu_status, cpu_reps, double(wl.cpu_envs));
        if (k < gpu_bounded.size()) {
          const Bounded& g = gpu_bounded[k];
          const size_t n = size_t(f.rays);
          const bool same = same_prefix(cb.depth, g.depth, n) &&
                            same_prefix(cb.status, g.status, n) &&
                            same_prefix(cb.samples, g.samples, n) &&
                            same_prefix(cb.bound_samples, g.bound_samples, n);
          out[wl.name]["bounded_gpu_equals_cpu"].push_back(same);
          std::printf("%s bounded (%s) gpu == cpu bitwise on the first %lld envs: %s\n",
                      wl.name.c_str(), bounded_forms[k].c_str(),
                      static_cast<long long>(wl.cpu_envs), same ? "yes" : "NO");
          if (!same) rc = 1;
        }
      }
    }
  }
  out["cpu_threads"] = describe_backend_location(false);
  std::printf("cpu backend: %s\n", describe_backend_location(false).c_str());
  std::printf(
      "(samp/ray: field samples per ray, march + probes + bisection; bnd/ray: march steps on the "
      "cell bounds; B/ray: 8 corners x 4 B per sample (at most: the memo reuses a cell's "
      "corners) + 1 B per bound step; x floor: median over "
      "the 4 B/ray output write at copy bandwidth)\n");
  std::ofstream(json_path) << out.dump(2) << "\n";
  return rc;
}
