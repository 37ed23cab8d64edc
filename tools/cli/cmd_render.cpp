// aerobatch render: generate a batch of seeded worlds, render a depth image per env (one or more
// cameras, at the scenario start looking at the goal unless poses are given) in one batched
// launch, and write the float32 depth tensor as .npy with its metadata as JSON beside it, plus
// optional colour-mapped PNGs.
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "envs/cell_bound.h"
#include "envs/families/params.h"
#include "envs/sensors/camera_pose.h"
#include "envs/sensors/depth_camera.h"
#if AEROBATCH_WITH_CUDA
#include "envs/sensors/depth_texture.h"
#endif
#include "envs/world_batch.h"
#include "envs/world_export.h"
#include "host/atomic_file.h"
#include "host/device_info.h"
#include "host/error.h"
#include "host/memory.h"
#include "host/npy.h"
#include "host/png.h"
#include "host/timer.h"
#include "tools/cli/args.h"
#include "tools/cli/batch_mpi.h"
#include "tools/cli/commands.h"
#include "tools/cli/partial_output.h"
#include "tools/cli/world_args.h"

namespace aerobatch::cli {

namespace {

struct RenderArgs {
  WorldArgs world;
  std::string width, height, hfov, poses, min_range = "0", max_range = "20", measure = "depth";
  std::string cameras = "0";
  std::string noise_sigma = "0", noise_growth = "0", dropout = "0", quantisation = "0";
  std::string noise_seed = "0", frame = "0";
  std::string backend = "auto", fast = "off", march = "exact", png, out;
  bool quiet = false, resume = false;
  std::string inputs;  // the options that decide the results (a partial output records them)
};

// --fast: the exact mode (the default) or the CUDA-only fast mode's texel precision
// (envs/sensors/depth_texture.h); --march bounded: the exact mode marching on the 8-bit cell
// bounds far from surfaces (envs/cell_bound.h), on either backend; --march cell-slope: the exact
// mode with the cell-slope stride (DepthRenderConfig::cell_slope), on either backend.
enum class DepthMode { kExact, kBounded, kCellSlope, kFastFloat, kFastHalf };

const char* depth_mode_name(DepthMode m) {
  switch (m) {
    case DepthMode::kFastFloat: return "fast-float";
    case DepthMode::kFastHalf: return "fast-half";
    case DepthMode::kBounded: return "bounded";
    case DepthMode::kCellSlope: return "cell-slope";
    default: return "exact";
  }
}

// The cell bounds' quantum: 1/16 voxel (3.1 cm at 0.5 m; codes saturate at 15.9 voxels).
constexpr float kBoundQuantumVoxels = 1.0f / 16.0f;

// --march on top of --fast's mode: bounded and cell-slope only with the exact mode.
DepthMode parse_march(const std::string& text, DepthMode fast_mode) {
  if (text != "exact" && text != "bounded" && text != "cell-slope")
    throw InputError("--march", quoted(text), "exact, bounded or cell-slope");
  if (text == "exact") return fast_mode;
  if (fast_mode != DepthMode::kExact)
    throw InputError("--march", quoted(text),
                     "exact with --fast float or half (the fast mode marches on its texture)");
  return text == "bounded" ? DepthMode::kBounded : DepthMode::kCellSlope;
}

// ", fast-half" in the summary line; nothing for the exact mode (its line is unchanged)
std::string mode_note(DepthMode m) {
  return m == DepthMode::kExact ? std::string() : std::string(", ") + depth_mode_name(m);
}

// --fast MODE on the resolved backend: off always; float or half only on the cuda backend.
DepthMode parse_fast(const std::string& text, Backend backend, const std::string& backend_text) {
  if (text == "off") return DepthMode::kExact;
  if (text != "float" && text != "half")
    throw InputError("--fast", quoted(text), "off, float or half");
  if (!AEROBATCH_WITH_CUDA)
    throw InputError(
        "--fast", quoted(text),
        "off (this build has no CUDA backend, and the fast mode needs the cuda backend)");
  if (backend != Backend::kCuda)
    throw InputError("--fast", quoted(text),
                     backend_text == "auto"
                         ? "off with the cpu backend (--backend auto found no CUDA device; the "
                           "fast mode needs the cuda backend)"
                         : "off with the cpu backend (the fast mode needs the cuda backend)");
  return text == "half" ? DepthMode::kFastHalf : DepthMode::kFastFloat;
}

constexpr double kPi = 3.14159265358979323846;

// A finite number in [lo, hi] (open at either end when the flag says so).
double parse_number(const std::string& flag, const std::string& text, double lo, bool lo_open,
                    double hi, bool hi_open, const std::string& allowed) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  const bool ok = number_text_starts_well(text) && end == text.c_str() + text.size() &&
                  errno != ERANGE && std::isfinite(v) && (lo_open ? v > lo : v >= lo) &&
                  (hi_open ? v < hi : v <= hi);
  if (!ok) throw InputError(flag, quoted(text), allowed);
  return v;
}

std::vector<double> parse_yaws(const std::string& flag, const std::string& text) {
  const std::string allowed = "1.." + std::to_string(kMaxCamerasPerRig) +
                              " comma-separated yaws in [-360, 360] degrees (camera about body z)";
  std::vector<double> yaws;
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    const std::string part =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    try {
      yaws.push_back(parse_number(flag, part, -360.0, false, 360.0, false, allowed));
    } catch (const InputError&) {
      throw InputError(flag, quoted(text), allowed);  // the whole list, not the bad part
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (yaws.size() > size_t(kMaxCamerasPerRig)) throw InputError(flag, quoted(text), allowed);
  return yaws;
}

std::string shape_text(const std::vector<int64_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + (shape.size() == 1 ? ",)" : ")");
}

// POSES.npy: float32 (count, 7), finite, unit quaternions; every failure names --poses.
std::vector<float> read_poses(const std::string& path, int64_t count) {
  const NpyArray a = read_npy(path, "--poses");
  const std::string allowed = "float32 (N, 7) with N = --count (" + std::to_string(count) +
                              "): x, y, z, qw, qx, qy, qz, body to world";
  if (a.dtype != NpyDtype::kFloat32)
    throw InputError("--poses", quoted(path) + " of dtype " + npy_dtype_name(a.dtype), allowed);
  if (a.shape.size() != 2 || a.shape[0] != count || a.shape[1] != kPoseFloats)
    throw InputError("--poses", quoted(path) + " of shape " + shape_text(a.shape), allowed);
  std::vector<float> poses(size_t(count) * kPoseFloats);
  std::memcpy(poses.data(), a.data.data(), poses.size() * sizeof(float));
  validate_poses(poses, count, "--poses", quoted(path));
  return poses;
}

// Google's polynomial fit of the Turbo colour map, x in [0, 1].
std::array<uint8_t, 3> turbo(double x) {
  x = x < 0.0 ? 0.0 : (x > 1.0 ? 1.0 : x);
  const double x2 = x * x, x3 = x2 * x, x4 = x3 * x, x5 = x4 * x;
  const double r = 0.13572138 + 4.61539260 * x - 42.66032258 * x2 + 132.13108234 * x3 -
                   152.94239396 * x4 + 59.28637943 * x5;
  const double g = 0.09140261 + 2.19418839 * x + 4.84296658 * x2 - 14.18503333 * x3 +
                   4.27729857 * x4 + 2.82956604 * x5;
  const double b = 0.10667330 + 12.64194608 * x - 60.58204836 * x2 + 110.36276771 * x3 -
                   89.90310912 * x4 + 27.34824973 * x5;
  const auto byte = [](double c) {
    c = c < 0.0 ? 0.0 : (c > 1.0 ? 1.0 : c);
    return uint8_t(std::lround(c * 255.0));
  };
  return {byte(r), byte(g), byte(b)};
}

// One env's cameras side by side: near = red, far = dark blue, no return = black.
std::vector<uint8_t> colour_map(const float* depth, int cams, int h, int w, double lo_m,
                                double hi_m) {
  std::vector<uint8_t> rgb(size_t(cams) * h * w * 3, 0);
  for (int c = 0; c < cams; ++c)
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const float d = depth[(size_t(c) * h + v) * w + u];
        if (d == kDepthNoReturn) continue;
        const std::array<uint8_t, 3> col = turbo(1.0 - (double(d) - lo_m) / (hi_m - lo_m));
        uint8_t* p = &rgb[((size_t(v) * cams + c) * w + u) * 3];
        p[0] = col[0];
        p[1] = col[1];
        p[2] = col[2];
      }
  return rgb;
}

std::string png_path(const std::string& prefix, uint64_t world) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "_%06llu.png", static_cast<unsigned long long>(world));
  return prefix + buf;
}

nlohmann::json pose_json(const float* p) {
  return nlohmann::json::array({p[0], p[1], p[2], p[3], p[4], p[5], p[6]});
}

// Everything the command line says, checked (no files read, nothing written).
struct RenderJob {
  WorldSelection selection;
  int32_t width = 0, height = 0;
  double hfov_deg = 0, min_range = 0, max_range = 0;
  std::vector<double> yaws;
  DepthRenderConfig config;
  PinholeIntrinsics k;
  uint32_t frame = 0;
  Backend backend = Backend::kCpu;
  DepthMode mode = DepthMode::kExact;
  int cams = 0;
  int64_t pixels_per_env = 0;
  std::string request;  // --count in the user's words, for memory errors
};

// The lines after the timing: how the rays ended and what was written.
void print_outcome(const int64_t by_status[8], double rays, const RenderArgs& a,
                   const std::vector<int64_t>& shape, int64_t count, uint64_t first) {
  std::printf(
      "  valid %.1f%%, no hit %.1f%%, camera inside %.1f%%, out of range %.1f%%, "
      "dropout %.1f%%, steps exhausted %.2f%%\n",
      100.0 * by_status[kDepthValid] / rays, 100.0 * by_status[kDepthNoHit] / rays,
      100.0 * by_status[kDepthCameraInside] / rays, 100.0 * by_status[kDepthOutOfRange] / rays,
      100.0 * by_status[kDepthDropout] / rays, 100.0 * by_status[kDepthMaxSteps] / rays);
  std::printf("  wrote %s %s float32 and %s", a.out.c_str(), shape_text(shape).c_str(),
              metadata_path_for(a.out).c_str());
  if (!a.png.empty())
    std::printf(", %lld PNG%s %s ..", static_cast<long long>(count), count == 1 ? "" : "s",
                png_path(a.png, first).c_str());
  std::printf("\n");
}

RenderJob parse_render(const RenderArgs& a) {
  RenderJob j;
  const WorldSelection selection = parse_world_args(a.world);
  const int64_t count = selection.count;

  const int32_t width = int32_t(parse_int("--width", a.width, 1, 16384));
  const int32_t height = int32_t(parse_int("--height", a.height, 1, 16384));
  const double hfov_deg =
      parse_number("--hfov", a.hfov, 0.0, true, 180.0, true, "degrees in (0, 180)");
  const double min_range =
      parse_number("--min-range", a.min_range, 0.0, false, 1e6, false, "metres in [0, 1e6]");
  const double max_range = parse_number("--max-range", a.max_range, min_range, true, 1e6, false,
                                        "metres in (--min-range, 1e6]");
  if (a.measure != "depth" && a.measure != "range")
    throw InputError("--measure", quoted(a.measure),
                     "depth (along the optical axis) or range (along the ray)");
  const std::vector<double> yaws = parse_yaws("--cameras", a.cameras);

  DepthRenderConfig config;
  const PinholeIntrinsics k = pinhole_from_hfov(width, height, hfov_deg);
  for (double yaw_deg : yaws) {
    DepthCamera cam;
    cam.intrinsics = k;
    const double half = 0.5 * yaw_deg * kPi / 180.0;  // host trig: an input to the kernel
    cam.T_body_camera.rotation = Quat{float(std::cos(half)), 0.0f, 0.0f, float(std::sin(half))};
    cam.min_range_m = float(min_range);
    cam.max_range_m = float(max_range);
    config.cameras.push_back(cam);
  }
  config.measure = a.measure == "range" ? DepthMeasure::kAlongRay : DepthMeasure::kAlongAxis;
  const std::string nonneg = "a finite number >= 0";
  config.noise.sigma_at_zero_m =
      float(parse_number("--noise-sigma", a.noise_sigma, 0.0, false, 1e3, false, nonneg + " (m)"));
  config.noise.sigma_growth_per_m = float(
      parse_number("--noise-growth", a.noise_growth, 0.0, false, 1e3, false, nonneg + " (1/m)"));
  config.noise.dropout_probability = float(
      parse_number("--dropout", a.dropout, 0.0, false, 1.0, false, "a probability in [0, 1]"));
  config.noise.quantisation_step_m = float(parse_number(
      "--quantisation", a.quantisation, 0.0, false, 1e3, false, nonneg + " (m; 0 = off)"));
  config.noise.seed = parse_uint64("--noise-seed", a.noise_seed);
  const uint32_t frame = uint32_t(parse_int("--frame", a.frame, 0, 4294967295LL));
  validate_depth_config(config);

  j.selection = selection;
  j.width = width;
  j.height = height;
  j.hfov_deg = hfov_deg;
  j.min_range = min_range;
  j.max_range = max_range;
  j.yaws = yaws;
  j.config = config;
  j.k = k;
  j.frame = frame;
  j.backend = parse_backend(a.backend);
  j.mode = parse_march(a.march, parse_fast(a.fast, j.backend, a.backend));
  j.config.cell_slope = j.mode == DepthMode::kCellSlope;
  j.cams = int(config.cameras.size());
  j.pixels_per_env = int64_t(j.cams) * width * height;
  j.request =
      "--count " + a.world.count + " at " + std::to_string(j.pixels_per_env) + " pixels per env";
  (void)count;
  return j;
}

// The metadata document of a render of `shape` whose envs are `envs` ({index, pose_world_body}).
nlohmann::json render_doc(const RenderArgs& a, const RenderJob& j,
                          const std::vector<int64_t>& shape, nlohmann::json envs) {
  const WorldSpec& spec = j.selection.spec;
  const PinholeIntrinsics& k = j.k;
  const int cams = j.cams;
  const int32_t width = j.width, height = j.height;
  const double hfov_deg = j.hfov_deg, min_range = j.min_range, max_range = j.max_range;
  const DepthRenderConfig& config = j.config;
  const std::vector<double>& yaws = j.yaws;
  const uint32_t frame = j.frame;
  nlohmann::json doc;
  doc["format"] = "aerobatch.depth/1";
  doc["shape"] = shape;
  doc["dtype"] = "float32";
  doc["layout"] = cams > 1 ? "[env][camera][v][u], C order" : "[env][v][u], C order";
  doc["units"] = "m";
  doc["measure"] =
      a.measure == "range" ? "range along the pixel's ray" : "depth along the optical axis";
  doc["depth_mode"] = depth_mode_name(j.mode);
  if (j.mode == DepthMode::kBounded)
    doc["bounded_march"] = {{"bound_quantum_voxels", kBoundQuantumVoxels},
                            {"bound_switch_voxels", config.bound_switch_voxels},
                            {"solve_surface_cells", config.solve_surface_cells}};
  doc["no_return_value"] = kDepthNoReturn;
  doc["no_return_means"] =
      "no surface within [min_range, max_range] inside the grid, camera inside an obstacle, "
      "dropout, or trace steps exhausted";
  doc["camera_frame"] =
      "x forward (optical axis), y left, z up; pixel (u, v) looks along "
      "(1, -(u + 0.5 - cx) / fx, -(v + 0.5 - cy) / fy)";
  doc["intrinsics"] = {{"width", width}, {"height", height}, {"fx", k.fx_px},       {"fy", k.fy_px},
                       {"cx", k.cx_px},  {"cy", k.cy_px},    {"hfov_deg", hfov_deg}};
  doc["min_range_m"] = min_range;
  doc["max_range_m"] = max_range;
  nlohmann::json cam_json = nlohmann::json::array();
  for (int c = 0; c < cams; ++c) {
    const RigidTransform& T = config.cameras[size_t(c)].T_body_camera;
    const float p[7] = {T.translation_m.x, T.translation_m.y, T.translation_m.z, T.rotation.w,
                        T.rotation.x,      T.rotation.y,      T.rotation.z};
    cam_json.push_back({{"yaw_deg", yaws[size_t(c)]}, {"T_body_camera", pose_json(p)}});
  }
  doc["cameras"] = cam_json;
  doc["noise"] = {{"sigma_at_zero_m", config.noise.sigma_at_zero_m},
                  {"sigma_growth_per_m", config.noise.sigma_growth_per_m},
                  {"dropout_probability", config.noise.dropout_probability},
                  {"quantisation_step_m", config.noise.quantisation_step_m},
                  {"seed", config.noise.seed},
                  {"frame", frame}};
  doc["family"] = family_name(spec.family);
  doc["seed"] = spec.seed;
  doc["poses_from"] = a.poses.empty() ? "scenario start looking at the goal" : a.poses;
  doc["envs"] = std::move(envs);
  return doc;
}

// Renders every camera of every env of `batch` (poses_world_body: (batch.size(), 7) on its
// backend; env e keyed as env first + e) into `out` in the job's mode, and returns the render's
// milliseconds. The fast mode first copies the batch's field into its texture atlas, the bounded
// march builds the field's cell bounds (neither timed, as in bench_render; the atlas refuses a
// batch whose copy does not fit).
double render_batch(const RenderJob& j, const WorldBatch& batch, const float* poses_world_body,
                    uint64_t first, const DepthOutputs& out) {
  Timer timer(j.backend);
  if (j.mode == DepthMode::kExact || j.mode == DepthMode::kCellSlope) {
    timer.start();
    render_depth(j.backend, batch.view(), poses_world_body, j.config, first, j.frame, out);
    return timer.stop_ms();
  }
  if (j.mode == DepthMode::kBounded) {
    const CellBounds bounds(j.backend, batch.view(), kBoundQuantumVoxels);
    timer.start();
    render_depth(j.backend, batch.view(), poses_world_body, j.config, first, j.frame, out,
                 DepthKernel::kAuto, bounds.view());
    return timer.stop_ms();
  }
#if AEROBATCH_WITH_CUDA
  const EsdfTexture atlas(batch.view(), j.mode == DepthMode::kFastHalf ? TexturePrecision::kHalf
                                                                       : TexturePrecision::kFloat);
  timer.start();
  render_depth_fast(atlas, poses_world_body, j.config, first, j.frame, out);
  return timer.stop_ms();
#else
  throw std::logic_error("render: the fast mode in a build without CUDA");  // parse_fast refuses
#endif
}

void run_render(const RenderArgs& a) {
  // validate everything before any expensive work
  const RenderJob job = parse_render(a);
  const WorldSpec& spec = job.selection.spec;
  const int64_t count = job.selection.count;
  const uint64_t first = job.selection.first;
  const int32_t width = job.width, height = job.height;
  const double hfov_deg = job.hfov_deg, min_range = job.min_range, max_range = job.max_range;
  const Backend backend = job.backend;
  check_tensor_output(a.out);
  if (!a.png.empty()) check_writable_output("--png", png_path(a.png, first));
  const int cams = job.cams;
  const int64_t pixels_per_env = job.pixels_per_env;
  const std::string& request = job.request;
  // the host copy of the depth tensor and its status codes
  require_memory(Backend::kCpu,
                 checked_mul(uint64_t(count), uint64_t(pixels_per_env) * 5u, "--count", request),
                 "--count", request);
  const std::vector<float> given_poses =
      a.poses.empty() ? std::vector<float>() : read_poses(a.poses, count);

  // worlds, poses, one render launch (AEROBATCH_TIMELINE=1 prints when each step ends)
  timeline("render: inputs checked");
  const WorldBatch batch = WorldBatch::generate(backend, spec, first, count);
  timeline("render: worlds generated");
  const std::vector<float> poses = a.poses.empty() ? scenario_start_poses(batch) : given_poses;
  const Buffer<float> d_poses = buffer_from_host(backend, poses);
  timeline("render: poses");
  require_memory(backend,
                 checked_mul(uint64_t(count), uint64_t(pixels_per_env) * 5u, "--count", request),
                 "--count", request);
  Buffer<float> d_depth(backend, count * pixels_per_env);
  Buffer<uint8_t> d_status(backend, count * pixels_per_env);
  DepthOutputs outputs;
  outputs.depth_m = d_depth.data();
  outputs.status = d_status.data();
  const double render_ms = render_batch(job, batch, d_poses.data(), first, outputs);
  timeline("render: rendered");
  const std::vector<float> depth = d_depth.to_host();
  const std::vector<uint8_t> status = d_status.to_host();
  timeline("render: depth copied to the host");

  int64_t by_status[8] = {0};
  for (uint8_t s : status) ++by_status[s < 8 ? s : 7];

  // outputs: the tensor, its metadata, the images; all renamed into place together
  AtomicFileSet files;
  std::vector<int64_t> shape{count};
  if (cams > 1) shape.push_back(cams);
  shape.push_back(height);
  shape.push_back(width);
  write_npy(files.temp_path_for(a.out), NpyDtype::kFloat32, shape, depth.data());
  timeline("render: tensor written");

  nlohmann::json envs = nlohmann::json::array();
  for (int64_t e = 0; e < count; ++e)
    envs.push_back({{"index", batch.info()[size_t(e)].index},
                    {"pose_world_body", pose_json(poses.data() + e * kPoseFloats)}});
  const nlohmann::json doc = render_doc(a, job, shape, std::move(envs));
  {
    const std::string json_tmp = files.temp_path_for(metadata_path_for(a.out));
    std::ofstream json(json_tmp);
    json << doc.dump(1) << "\n";
    json.close();
    if (!json) throw std::runtime_error("could not write " + json_tmp);
  }
  if (!a.png.empty())
    for (int64_t e = 0; e < count; ++e) {
      const std::vector<uint8_t> rgb =
          colour_map(depth.data() + e * pixels_per_env, cams, height, width, min_range, max_range);
      write_png(files.temp_path_for(png_path(a.png, first + uint64_t(e))), cams * width, height, 3,
                rgb);
    }
  files.commit();
  timeline("render: files committed");

  if (!a.quiet) {
    const double rays = double(count) * double(pixels_per_env);
    std::printf("rendered %lld %s world%s x %d camera%s of %d x %d (hfov %g deg, %s%s) on %s\n",
                static_cast<long long>(count), family_name(spec.family), count == 1 ? "" : "s",
                cams, cams == 1 ? "" : "s", width, height, hfov_deg, a.measure.c_str(),
                mode_note(job.mode).c_str(),
                describe_backend_location(backend == Backend::kCuda).c_str());
    std::printf(
        "  render %.3f ms (%.1f M rays/s; single run, includes first-call costs; bench/ "
        "has medians)\n",
        render_ms, rays / (render_ms * 1e3));
    print_outcome(by_status, rays, a, shape, count, first);
  }
}

// Under mpirun -np R (R > 1), or with --resume: the envs to render (all, or those the partial
// output lacks, keyed by their world indices, so every pixel is the single process's) in chunks
// over the ranks; rank 0 stores each chunk as it arrives (partial_output.h) and, once all are
// there, writes the single process's files.
void run_render_ranks(const RenderArgs& a, const MpiRanks& ranks) {
  std::optional<RenderJob> job;
  const auto chunk_bytes = [&](EnvRange r) {
    return checked_mul(uint64_t(r.count), uint64_t(job->pixels_per_env) * 5u, "--count",
                       job->request);
  };
  const auto chunk_request = [&](EnvRange r) {
    return job->request + " (rank " + std::to_string(ranks.rank()) + ": " +
           describe_range(r, job->selection.count) + ")";
  };
  // rank 0 checks everything, reads --poses and opens the partial output before any expensive
  // work; the others get the batch's size, the pixels per env, the envs to render and the poses
  std::optional<PartialOutput> partial;
  std::vector<int64_t> shape;
  const std::optional<std::string> agreed = agree_on_inputs(ranks, [&] {
    job = parse_render(a);
    const int64_t count = job->selection.count;
    check_tensor_output(a.out);
    if (!a.png.empty()) check_writable_output("--png", png_path(a.png, job->selection.first));
    const std::vector<float> given =
        a.poses.empty() ? std::vector<float>() : read_poses(a.poses, count);
    const std::string pose_bytes(reinterpret_cast<const char*>(given.data()),
                                 given.size() * sizeof(float));
    shape = {count};
    if (job->cams > 1) shape.push_back(job->cams);
    shape.push_back(job->height);
    shape.push_back(job->width);
    const uint64_t pixels = uint64_t(job->pixels_per_env);
    partial.emplace(a.out, "--out", npy_header(NpyDtype::kFloat32, shape), count, pixels,
                    a.inputs + (given.empty() ? "" : " poses_fnv1a=" + fnv1a_hex(pose_bytes)),
                    a.resume);
    const std::vector<EnvRange> todo = partial->missing();
    const std::vector<EnvRange> first = chunk_plan(todo, ranks.size(), pixels)[0];
    if (!first.empty())
      require_memory(Backend::kCpu, chunk_bytes(first[0]), "--count", chunk_request(first[0]));
    const std::string ranges = encode_ranges(todo);
    return std::to_string(count) + " " + std::to_string(pixels) + " " +
           std::to_string(ranges.size()) + "\n" + ranges + pose_bytes;
  });
  if (!agreed) return;
  std::string parse_error;
  if (ranks.rank() != 0) try {
      job = parse_render(a);
    } catch (const std::exception& e) {
      parse_error = e.what();
    }
  const size_t nl = agreed->find('\n');
  std::istringstream sizes(agreed->substr(0, nl));
  int64_t count = 0, pixels_per_env = 0;
  size_t ranges_bytes = 0;
  sizes >> count >> pixels_per_env >> ranges_bytes;
  const std::vector<EnvRange> todo = decode_ranges(agreed->substr(nl + 1, ranges_bytes));
  const std::string pose_bytes = agreed->substr(nl + 1 + ranges_bytes);

  const std::vector<RankFailure> failures = run_chunks(
      ranks, todo, uint64_t(pixels_per_env),
      [&](EnvRange r) {
        if (!job) throw std::runtime_error(parse_error);
        require_memory(Backend::kCpu, chunk_bytes(r), "--count", chunk_request(r));
        const Backend backend = job->backend;
        const uint64_t first = job->selection.first + uint64_t(r.first);
        const std::string chunk = "render: rank " + std::to_string(ranks.rank()) + ", " +
                                  describe_range(r, job->selection.count) + ":";
        timeline((chunk + " begins").c_str());
        const WorldBatch batch = WorldBatch::generate(backend, job->selection.spec, first, r.count);
        timeline((chunk + " worlds generated").c_str());
        std::vector<float> poses;
        if (pose_bytes.empty()) {
          poses = scenario_start_poses(batch);
        } else {
          poses.resize(size_t(r.count) * kPoseFloats);
          std::memcpy(poses.data(), pose_bytes.data() + size_t(r.first) * kPoseFloats * 4,
                      poses.size() * sizeof(float));
        }
        const Buffer<float> d_poses = buffer_from_host(backend, poses);
        require_memory(backend, chunk_bytes(r), "--count", chunk_request(r));
        Buffer<float> d_depth(backend, r.count * pixels_per_env);
        Buffer<uint8_t> d_status(backend, r.count * pixels_per_env);
        DepthOutputs outputs;
        outputs.depth_m = d_depth.data();
        outputs.status = d_status.data();
        const double ms = render_batch(*job, batch, d_poses.data(), first, outputs);
        timeline((chunk + " rendered").c_str());
        ShareResult res;
        res.data = d_depth.to_host();
        int64_t counts[8] = {0};
        for (uint8_t st : d_status.to_host()) ++counts[st < 8 ? st : 7];
        nlohmann::json meta = {{"render_ms", ms}, {"rank", ranks.rank()}, {"status", counts}};
        meta["envs"] = nlohmann::json::array();
        for (int64_t e = 0; e < r.count; ++e)
          meta["envs"].push_back({{"index", batch.info()[size_t(e)].index},
                                  {"pose_world_body", pose_json(poses.data() + e * kPoseFloats)}});
        res.meta = meta.dump();
        return res;
      },
      [&](EnvRange r, const ShareResult& res) { partial->store(r, res.meta, res.data.data()); });
  if (ranks.rank() != 0) return;
  timeline("render: every chunk stored");
  if (!failures.empty())
    throw_rank_failures(failures, count, partial->stored_envs(), partial->data_path());

  // every chunk is stored: the metadata and PNGs of all in env order, the tensor moved into place
  // the ranks render at once, each its chunks one after another: the render took the longest
  // rank's chunks together
  std::map<int, double> rank_ms;
  int64_t by_status[8] = {0};
  nlohmann::json envs = nlohmann::json::array();
  AtomicFileSet files;
  std::vector<float> depth(static_cast<size_t>(pixels_per_env));
  for (const PartialOutput::Stored& s : partial->stored()) {
    nlohmann::json part = nlohmann::json::parse(s.meta);
    rank_ms[part.value("rank", 0)] += part["render_ms"].get<double>();
    for (int i = 0; i < 8; ++i) by_status[i] += part["status"][size_t(i)].get<int64_t>();
    for (nlohmann::json& e : part["envs"]) envs.push_back(std::move(e));
    for (int64_t e = s.range.first; !a.png.empty() && e < s.range.end(); ++e) {
      partial->read({e, 1}, depth.data());
      const std::vector<uint8_t> rgb = colour_map(depth.data(), job->cams, job->height, job->width,
                                                  job->min_range, job->max_range);
      write_png(files.temp_path_for(png_path(a.png, job->selection.first + uint64_t(e))),
                job->cams * job->width, job->height, 3, rgb);
    }
  }
  partial->close_data();
  const nlohmann::json doc = render_doc(a, *job, shape, std::move(envs));
  write_text_file(files.temp_path_for(metadata_path_for(a.out)), doc.dump(1) + "\n");
  files.adopt(partial->data_path(), a.out);
  files.commit();
  partial->remove();
  timeline("render: files committed");

  if (!a.quiet) {
    const double rays = double(count) * double(pixels_per_env);
    std::printf(
        "rendered %lld %s world%s x %d camera%s of %d x %d (hfov %g deg, %s%s) on %d rank%s, "
        "rank 0 on %s\n",
        static_cast<long long>(count), family_name(job->selection.spec.family),
        count == 1 ? "" : "s", job->cams, job->cams == 1 ? "" : "s", job->width, job->height,
        job->hfov_deg, a.measure.c_str(), mode_note(job->mode).c_str(), ranks.size(),
        ranks.size() == 1 ? "" : "s",
        describe_backend_location(job->backend == Backend::kCuda).c_str());
    double render_ms = 0;
    for (const auto& [rank, ms] : rank_ms) render_ms = std::fmax(render_ms, ms);
    std::printf(
        "  render %.3f ms (the slowest rank's chunks together; %.1f M rays/s; single run)\n",
        render_ms, rays / (render_ms * 1e3));
    print_outcome(by_status, rays, a, shape, count, job->selection.first);
  }
}

}  // namespace

void add_render_command(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand(
      "render", "render depth images of seeded worlds (float32 .npy + .json, optional PNGs)");
  add_world_options(cmd, args->world, "family parameters, NAME=VALUE (see worlds --help)");
  cmd->add_option("--width", args->width, "image width in pixels, 1..16384")->required();
  cmd->add_option("--height", args->height, "image height in pixels, 1..16384")->required();
  cmd->add_option("--hfov", args->hfov, "horizontal field of view in degrees, in (0, 180)")
      ->required();
  cmd->add_option("--poses", args->poses,
                  "float32 .npy (N, 7): x, y, z, qw, qx, qy, qz, body to world (default: each "
                  "env at its scenario start looking at its goal, no roll)");
  cmd->add_option("--min-range", args->min_range, "metres; nearer readings are no return (0)");
  cmd->add_option("--max-range", args->max_range, "metres (default 20)");
  cmd->add_option("--measure", args->measure,
                  "depth (along the optical axis, default) or range (along the ray)");
  cmd->add_option("--cameras", args->cameras,
                  "camera yaws about body z in degrees, comma-separated, 1..8 cameras (default "
                  "0); several give (N, cams, H, W)");
  cmd->add_option("--noise-sigma", args->noise_sigma, "depth noise sigma at 0 m, metres (0)");
  cmd->add_option("--noise-growth", args->noise_growth,
                  "sigma growth b in sigma = a + b d^2, per metre (0)");
  cmd->add_option("--dropout", args->dropout, "probability a valid pixel reads no return (0)");
  cmd->add_option("--quantisation", args->quantisation, "depth step in metres (0: off)");
  cmd->add_option("--noise-seed", args->noise_seed, "noise seed, 64-bit (0)");
  cmd->add_option("--frame", args->frame, "frame number keying the noise, 32-bit (0)");
  cmd->add_option("--backend", args->backend, "auto, cpu or cuda (default auto)");
  cmd->add_option("--fast", args->fast,
                  "off (default: the exact mode), float or half: the opt-in fast mode (texture "
                  "atlas, hardware trilinear filtering), CUDA only; its error against the exact "
                  "mode is in bench/RESULTS.md");
  cmd->add_option("--march", args->march,
                  "exact (default) or bounded: stride on 8-bit lower bounds of the field through "
                  "cells that touch no obstacle and solve for the crossing in those that do (the "
                  "same guarantee, far fewer field reads; a ray that only grazes a surface within "
                  "the exact mode's 1/128-voxel threshold passes it), either backend; or "
                  "cell-slope: strides bounded by each sample's own cell (the same guarantee, "
                  "about 30 % fewer samples: faster on the CPU, slower on an H100 or H200; "
                  "bench/RESULTS.md)");
  cmd->add_option("--png", args->png,
                  "write PREFIX_WWWWWW.png per env (W = world index): cameras side by side, near "
                  "red, far blue, no return black");
  cmd->add_option("--out", args->out, "output DEPTH.npy; DEPTH.json is written beside it")
      ->required();
  cmd->add_flag("--quiet", args->quiet, "print nothing on success");
  cmd->add_flag("--resume", args->resume,
                "complete the partial output (DEPTH.npy.partial) that a failed MPI rank left, "
                "rendering only the envs it lacks");
  cmd->callback([args, cmd] {
    // the PNGs come from the tensor: the prefix does not change what is computed
    args->inputs = options_text(*cmd, {"--backend", "--out", "--png", "--quiet", "--resume"});
    run_on_ranks([&](const MpiRanks& ranks) {
      if (ranks.size() > 1 || args->resume)
        run_render_ranks(*args, ranks);
      else
        run_render(*args);
    });
  });
}

}  // namespace aerobatch::cli
