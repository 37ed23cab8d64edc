// Benchmark: batched quadrotor steps (SE(3) control + flatness feed-forward + desaturating mixer,
// then RK4 with motor lag and drag) at 1e4, 1e5 and 1e6 envs, on the CPU backend and on CUDA when
// present at run time. Reports env-steps per second (an env-step is one integrator step: K control
// steps x substeps per launch), the bytes one env-step must move (SoA state read + write,
// parameters read, error accumulators read + write, the reference's coefficients read, per launch,
// divided by the env-steps of a launch), the floor those bytes imply at the copy bandwidth
// measured in the same process, and the ratio to it. The CUDA state and error accumulators after
// the timed runs are checked bit for bit against the CPU's. Three references: `shared` (the figure
// eight, one flat output for all envs per control step, evaluated on the host: K of them per
// launch, QuadBatch::rollout_controlled, where K > 1), `shared-traj` (one
// minimum-snap trajectory that every env flies, stored per env) and `own` (each env its own
// minimum-snap trajectory, evaluated inside the step: 256 distinct random walks of 5 waypoints,
// env i flying walk i % 256, stored per env so the bytes are those of distinct trajectories); the
// last two by QuadBatch::rollout_tracking; each reference at each K of --control-steps.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench/bench_timing.h"
#include "envs/vehicles/quad_batch.h"
#include "envs/vehicles/trajectory_batch.h"
#include "envs/vehicles/vehicle.h"
#include "host/device_info.h"
#include "kernels/core/philox.h"
#include "kernels/core/sampling.h"
#include "planners/trajectory/min_snap.h"
#include "planners/trajectory/reference.h"

using namespace aerobatch;

namespace {

// Host memcpy bandwidth (read + write) of a 256 MiB buffer: the CPU floor's ceiling.
double host_copy_bandwidth_gbps() {
  const size_t bytes = size_t(256) << 20;
  std::vector<char> a(bytes, 1), b(bytes, 0);
  double best = 1e30;
  for (int r = 0; r < 5; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    std::memcpy(b.data(), a.data(), bytes);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (s < best) best = s;
  }
  return 2.0 * double(bytes) / (best * 1e9);
}

// 256 random walks of 5 waypoints (1 to 2 m steps) starting at (0, 0, 1.5), zero yaw
std::vector<MinSnapTrajectory> walks() {
  std::vector<MinSnapTrajectory> out;
  for (uint64_t w = 0; w < 256; ++w) {
    const RandomStream rng{w + 1, 0x57414C4Bu};  // "WALK"
    std::vector<std::array<double, 3>> wp{{0.0, 0.0, 1.5}};
    for (uint32_t k = 1; k < 5; ++k) {
      const Philox4x32Counter b = rng.draw4(0, k);
      const std::array<double, 3> p = wp.back();
      wp.push_back({p[0] + 1.0 + uniform_float(b.v[0]), p[1] + 2.0 * uniform_float(b.v[1]) - 1.0,
                    p[2] + 0.6 * uniform_float(b.v[2]) - 0.3});
    }
    out.push_back(min_snap_through(wp, {}, 1.0, 1.0));
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_dynamics: batched quadrotor control + RK4 steps"};
  int reps = 20, substeps = 1;
  int64_t cpu_max_envs = 1000000;
  std::vector<int> min_blocks{1, 2}, control_steps{1};
  std::vector<int64_t> sizes{10000, 100000, 1000000};
  std::string vehicle = "crazyflie", json_path = "bench_dynamics.json";
  app.add_option("--reps", reps, "timed repetitions per size");
  app.add_option("--substeps", substeps, "integrator steps per launch (control once per launch)");
  app.add_option("--sizes", sizes, "env counts");
  app.add_option("--min-blocks", min_blocks,
                 "CUDA register budgets to time: blocks of 256 threads per SM (1, 2, 3; "
                 "default 1 2; QuadBatch uses 2)")
      ->check(CLI::Range(1, 3));
  app.add_option("--control-steps", control_steps,
                 "control steps per launch (K) to time for the trajectory references (default 1)")
      ->check(CLI::Range(1, QuadBatch::kMaxControlSteps));
  app.add_option("--cpu-max-envs", cpu_max_envs,
                 "largest size the CPU baseline runs (default 1e6)");
  app.add_option("--vehicle", vehicle, "crazyflie or hummingbird");
  app.add_option("--json", json_path, "JSON output");
  CLI11_PARSE(app, argc, argv);

  const VehiclePreset v = vehicle_preset(vehicle);
  const dyn::Se3Gains<float> gains = float_gains(v.gains);
  AnalyticReference ref;
  ref.kind = "figure8";
  const float dt = 0.002f;
  const DeviceInfo dev = device_info();
  const bool cuda = cuda_available();
  const double bw_cpu = host_copy_bandwidth_gbps();
  const double bw_gpu = cuda ? bench::copy_bandwidth_gbps(reps) : 0.0;
  const double bytes_per_step = double(QuadBatch::bytes_per_env_launch(true)) / substeps;
  nlohmann::json out;
  out["device"] = dev.present ? dev.name : "none";
  out["workload"] = {{"vehicle", vehicle},
                     {"substeps", substeps},
                     {"dt", dt},
                     {"reps", reps},
                     {"control_steps", control_steps},
                     {"bytes_per_env_step", bytes_per_step}};
  std::printf(
      "bench_dynamics: %s, RK4 + SE(3) + mixer + motor lag, %d substep(s)/launch, %d reps, "
      "device: %s\n",
      vehicle.c_str(), substeps, reps, dev.present ? dev.name.c_str() : "none");
  std::printf("copy bandwidth (read + write): host %.1f GB/s%s; %.1f bytes per env-step\n", bw_cpu,
              cuda ? (", device " + std::to_string(int(bw_gpu)) + " GB/s").c_str() : "",
              bytes_per_step);
  std::vector<Backend> backends{Backend::kCpu};
  if (cuda) backends.push_back(Backend::kCuda);
  const std::vector<MinSnapTrajectory> distinct = walks();
  for (const std::string mode : {"shared", "shared-traj", "own"}) {
    const bool traj = mode != "shared", own = mode == "own";
    for (const int K : control_steps) {
      // bytes of a trajectory reference per launch: one segment's 4 x 8 coefficients, the
      // segment times scanned (at most 5 of them) and the segment count; the K control steps of
      // a launch read the same ones again, from cache (a launch crossing into the next segment
      // reads that one too: not counted, the floor stays a floor)
      const double ref_bytes = traj ? 4 * 8 * 4 + 5 * 4 + 4 : 0;
      const double steps_per_launch = double(K) * substeps;
      const double bytes_mode =
          (double(QuadBatch::bytes_per_env_launch(true)) + ref_bytes) / steps_per_launch;
      std::printf("\nreference %s, %d control step(s)/launch: %.1f bytes per env-step\n",
                  mode.c_str(), K, bytes_mode);
      std::printf("%-8s %10s %10s %10s %10s %14s %10s %8s\n", "backend", "envs", "median ms",
                  "min ms", "max ms", "env-steps/s", "floor ms", "x floor");
      for (int64_t n : sizes) {
        const std::vector<dyn::QuadParams<float>> params =
            batch_params(v.params, n, true, Randomization{}, 1);
        std::vector<int64_t> which;
        if (traj)
          for (int64_t i = 0; i < n; ++i) which.push_back(own ? i % 256 : 0);
        const std::vector<MinSnapTrajectory> flown =
            own ? distinct : std::vector<MinSnapTrajectory>{distinct[0]};
        // state, then error max, then error sum of squares, per variant
        std::vector<std::vector<float>> finals;
        // (backend, register budget): the CPU once, CUDA at each --min-blocks
        std::vector<std::pair<Backend, int>> variants;
        for (Backend b : backends)
          if (b == Backend::kCpu)
            variants.push_back({b, 1});
          else
            for (int mb : min_blocks) variants.push_back({b, mb});
        for (const auto& variant : variants) {
          const Backend b = variant.first;
          if (b == Backend::kCpu && n > cpu_max_envs) continue;
          QuadBatch batch(b, params);
          batch.set_cuda_min_blocks(variant.second);
          std::unique_ptr<TrajectoryBatch> refs;
          if (traj) {
            refs = std::make_unique<TrajectoryBatch>(b, flown, which);
            batch.reset_hover(dyn::v3(0.0f, 0.0f, 1.5f));
          } else {
            const dyn::FlatOutput<double> f0 = ref.flat(0.0);
            batch.reset_hover(dyn::v3(float(f0.p.x), float(f0.p.y), float(f0.p.z)));
          }
          int64_t k = 0;
          const bench::Stats st = bench::time_reps(b, reps, [&] {
            const double t = double(k++) * K * dt * substeps;
            if (traj) {
              batch.rollout_tracking(*refs, float(t), gains, dt, substeps, K,
                                     dyn::Integrator::kRk4);
            } else if (K == 1) {
              batch.step_controlled(cast_flat<float>(ref.flat(t)), gains, dt, substeps,
                                    dyn::Integrator::kRk4);
            } else {  // the K references are computed and copied inside the timed region
              std::vector<dyn::FlatOutput<float>> seq;
              for (int j = 0; j < K; ++j)
                seq.push_back(cast_flat<float>(ref.flat(t + double(j) * dt * substeps)));
              batch.rollout_controlled(seq, gains, dt, substeps, dyn::Integrator::kRk4);
            }
          });
          std::vector<float> fin = batch.state();
          for (const std::vector<float>& e : {batch.error_max(), batch.error_sq_sum()})
            fin.insert(fin.end(), e.begin(), e.end());
          finals.push_back(std::move(fin));
          const double env_steps = double(n) * steps_per_launch;
          const double bw = b == Backend::kCuda ? bw_gpu : bw_cpu;
          const double floor_ms = bw > 0 ? env_steps * bytes_mode / (bw * 1e6) : 0.0;
          const std::string label = b == Backend::kCuda ? "cuda/b" + std::to_string(variant.second)
                                                        : std::string(backend_name(b));
          std::printf("%-8s %10lld %10.3f %10.3f %10.3f %14.3e %10.3f %8.1f\n", label.c_str(),
                      static_cast<long long>(n), st.median_ms, st.min_ms, st.max_ms,
                      env_steps / (st.median_ms * 1e-3), floor_ms,
                      floor_ms > 0 ? st.median_ms / floor_ms : 0.0);
          out["runs"].push_back({{"reference", mode},
                                 {"backend", backend_name(b)},
                                 {"cuda_min_blocks", variant.second},
                                 {"control_steps", K},
                                 {"envs", n},
                                 {"bytes_per_env_step", bytes_mode},
                                 {"median_ms", st.median_ms},
                                 {"min_ms", st.min_ms},
                                 {"max_ms", st.max_ms},
                                 {"env_steps_per_s", env_steps / (st.median_ms * 1e-3)},
                                 {"floor_ms", floor_ms}});
        }
        if (finals.size() >= 2) {
          bool same = true;
          for (size_t f = 1; f < finals.size(); ++f)
            same = same && finals[f].size() == finals[0].size() &&
                   std::memcmp(finals[f].data(), finals[0].data(),
                               finals[0].size() * sizeof(float)) == 0;
          std::printf("  %s, K %d, %lld envs: every variant bitwise equal: %s\n", mode.c_str(), K,
                      static_cast<long long>(n), same ? "yes" : "NO");
          // K = 1 keeps the key it always had
          const std::string key =
              mode + (K == 1 ? "" : "_K" + std::to_string(K)) + "_" + std::to_string(n);
          out["bitwise_equal"][key] = same;
        }
      }
    }
  }
  std::ofstream(json_path) << out.dump(2) << "\n";
  return 0;
}
