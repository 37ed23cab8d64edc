// Benchmark: world generation and the batched signed EDT (occupancy in, float32 ESDF out).
//
// Times each stage with CUDA events (median, min and max of --reps runs after a warm-up), counts
// the bytes the stage must move, measures the device's copy bandwidth in the same process and
// reports the floor those bytes imply and the ratio to it. Baselines in the same run: the portable
// three-pass EDT on the GPU, and the CPU backend on a sub-batch (per-voxel rates compared). The
// fused kernel's output is checked bit for bit against the portable passes and the CPU backend.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench/bench_timing.h"
#include "bench/cluster_phases.h"
#include "bench/edt_search_model.h"
#include "envs/esdf.h"
#include "envs/families/params.h"
#include "envs/world_batch.h"
#include "host/buffer.h"
#include "host/cuda_check.h"
#include "host/device_info.h"
#include "host/timer.h"

using namespace aerobatch;

namespace {

using bench::copy_bandwidth_gbps;
using bench::Stats;
using bench::time_reps;

size_t first_mismatch(const std::vector<float>& a, const std::vector<float>& b) {
  for (size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(&a[i], &b[i], sizeof(float)) != 0) return i;
  return a.size();
}

#if AEROBATCH_WITH_CUDA
// One launch of the default cluster form with its phase clocks (envs/esdf.h
// ClusterVariant::phase_clocks): each phase's median and 90th percentile per kind of block, and
// the cluster's critical path (bench/cluster_phases.h). The clocks' barriers make this launch a
// little slower than the timed ones.
void print_cluster_phases(const uint8_t* occ, float* esdf, int64_t count, const WorldSpec& spec,
                          nlohmann::json& out) {
  static_assert(bench::kPhaseSlots == detail::kClusterPhaseSlots, "bench/cluster_phases.h");
  detail::ClusterVariant v = detail::cluster_default_variant(spec.shape);
  const int cluster = detail::cluster_blocks_per_world(spec.shape, v);
  if (v.z_pass != detail::ClusterZPass::kLocalPairs || cluster <= 0) {
    std::printf("phases: the default form here is not the pairs z pass: no phase clocks\n");
    return;
  }
  Buffer<long long> clocks(Backend::kCuda, count * cluster * bench::kPhaseSlots);
  clocks.fill_bytes(0xFF);
  v.phase_clocks = clocks.data();
  detail::signed_edt_fused_cluster_cuda(occ, esdf, count, spec.shape, spec.resolution_m, v);
  AEROBATCH_CUDA_CHECK(cudaDeviceSynchronize());
  const bench::PhaseReport r = bench::summarize_phases(clocks.to_host(), cluster);
  std::printf("phases of the default (%d clusters of %d blocks; us, median / p90 a block):\n",
              r.path.clusters, cluster);
  std::printf("  %-22s %6s", "blocks", "n");
  for (int i = 1; i < bench::kPhases; ++i) std::printf(" %14s", bench::kPhaseNames[i]);
  std::printf("\n");
  for (const bench::PhaseGroup& g : r.groups) {
    const std::string name =
        std::string(g.pushed ? "pushed, " : "pulled, ") + std::to_string(g.planes) + " planes";
    std::printf("  %-22s %6d", name.c_str(), g.blocks);
    nlohmann::json j = {{"blocks", g.blocks}};
    for (int i = 1; i < bench::kPhases; ++i) {
      std::printf("   %5.2f / %5.2f", g.median_ns[i] * 1e-3, g.p90_ns[i] * 1e-3);
      j[bench::kPhaseNames[i]] = {{"median_us", g.median_ns[i] * 1e-3},
                                  {"p90_us", g.p90_ns[i] * 1e-3}};
    }
    std::printf("\n");
    out["phases"]["groups"][name] = j;
  }
  std::printf(
      "  cluster medians, us: start to the last pass 2 %.2f, then to the last columns %.2f, then "
      "to the last pass 3 %.2f; start to end %.2f\n",
      r.path.to_last_pass2 * 1e-3, r.path.to_last_columns * 1e-3, r.path.to_last_pass3 * 1e-3,
      r.path.total * 1e-3);
  out["phases"]["cluster_median_us"] = {{"to_last_pass2", r.path.to_last_pass2 * 1e-3},
                                        {"to_last_columns", r.path.to_last_columns * 1e-3},
                                        {"to_last_pass3", r.path.to_last_pass3 * 1e-3},
                                        {"total", r.path.total * 1e-3}};
}
#endif

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_esdf: batched world generation and signed EDT"};
  int64_t count = 4096, cpu_count = 64, model_worlds = 8;
  int reps = 20;
  std::string family = "forest", json_path = "bench_esdf.json";
  std::vector<std::string> params;
  std::vector<int> dims{80, 80, 24};
  app.add_option("--count", count, "worlds on the GPU");
  app.add_option("--cpu-count", cpu_count, "worlds for the CPU baseline");
  app.add_option("--reps", reps, "timed repetitions per stage");
  app.add_option("--family", family, "world family");
  app.add_option("--param", params, "family parameters NAME=VALUE");
  app.add_option("--dims", dims, "NX NY NZ")->expected(3);
  app.add_option("--model-worlds", model_worlds,
                 "worlds for the CPU count of the cluster kernel's searches and plane copies "
                 "(default 8; 0 skips)")
      ->check(CLI::Range(int64_t{0}, int64_t{4096}));
  bool phases = false;
  app.add_flag("--phases", phases,
               "also time the default cluster form's phases per block (the GPU's global timer)");
  std::vector<std::string> variant_keys;
  app.add_option("--variants", variant_keys,
                 "the cluster kernel's forms to time beside the default, by key (default: all)")
      ->delimiter(',');
  app.add_option("--json", json_path, "JSON output");
  CLI11_PARSE(app, argc, argv);
#if !AEROBATCH_WITH_CUDA
  if (!variant_keys.empty() || phases) {
    std::fprintf(stderr,
                 "bench_esdf: error: --%s: the cluster kernel's forms need a CUDA build "
                 "(this one has none)\n",
                 phases ? "phases" : "variants");
    return 2;
  }
#else
  // every key named, checked before anything runs
  for (const std::string& key : variant_keys) {
    bool known = false;
    std::string allowed;
    for (const detail::NamedClusterVariant& v : detail::cluster_variants()) {
      known = known || key == v.key;
      allowed += std::string(allowed.empty() ? "" : ", ") + v.key;
    }
    if (!known) {
      std::fprintf(stderr, "bench_esdf: error: --variants: unknown form '%s' (allowed: %s)\n",
                   key.c_str(), allowed.c_str());
      return 2;
    }
  }
#endif

  WorldSpec spec;
  spec.family = parse_family(family);
  spec.seed = 1;
  spec.shape = GridShape{dims[0], dims[1], dims[2]};
  for (const std::string& p : params) set_family_param(spec, p);
  validate_world_spec(spec);
  const GridShape s = spec.shape;
  nlohmann::json out;
  const DeviceInfo dev = device_info();
  out["device"] = dev.present ? dev.name : "none";
  out["workload"] = {{"family", family}, {"count", count}, {"dims", dims}, {"params", params}};
  std::printf("bench_esdf: %lld %s worlds of %d x %d x %d, %d reps, device: %s\n",
              static_cast<long long>(count), family.c_str(), s.nx, s.ny, s.nz, reps,
              dev.present ? dev.name.c_str() : "none");
  std::printf("%-34s %10s %10s %10s %12s %10s %8s\n", "stage", "median ms", "min ms", "max ms",
              "G voxels/s", "floor ms", "x floor");
  const auto row = [&](const char* name, const Stats& st, double voxels, double floor_ms) {
    std::printf("%-34s %10.3f %10.3f %10.3f %12.2f %10.3f %8.2f\n", name, st.median_ms, st.min_ms,
                st.max_ms, voxels / (st.median_ms * 1e6), floor_ms,
                floor_ms > 0 ? st.median_ms / floor_ms : 0.0);
    out["stages"][name] = {{"median_ms", st.median_ms},
                           {"min_ms", st.min_ms},
                           {"max_ms", st.max_ms},
                           {"gvoxels_per_s", voxels / (st.median_ms * 1e6)},
                           {"floor_ms", floor_ms},
                           {"ratio_to_floor", floor_ms > 0 ? st.median_ms / floor_ms : 0.0}};
  };

  int rc = 0;
  std::vector<float> gpu_fused;
  if (dev.present) {
    const double bw = copy_bandwidth_gbps(reps);
    out["copy_bandwidth_gbps"] = bw;
    std::printf("copy bandwidth (read + write): %.0f GB/s\n", bw);
    const double voxels = double(count) * double(s.voxels());
    Buffer<uint8_t> occ(Backend::kCuda, int64_t(voxels));
    Buffer<float> esdf(Backend::kCuda, int64_t(voxels));
    const Stats gen = time_reps(Backend::kCuda, reps, [&] {
      generate_occupancy(Backend::kCuda, spec, 0, count, occ.data());
    });
    row("gpu occupancy generation", gen, voxels, voxels * 1.0 / (bw * 1e6));
    out["fused_supported"] = fused_edt_supported(s);
    if (fused_edt_supported(s)) {
      esdf.fill_bytes(0xFF);
      const Stats fused = time_reps(Backend::kCuda, reps, [&] {
        signed_edt(Backend::kCuda, occ.data(), esdf.data(), count, s, spec.resolution_m,
                   EdtMethod::kFused);
      });
      row("gpu signed EDT, fused slab", fused, voxels, voxels * 5.0 / (bw * 1e6));
      gpu_fused = esdf.to_host();
    }
    std::vector<float> gpu_cluster;
    out["cluster_supported"] = fused_cluster_edt_supported(s);
    if (fused_cluster_edt_supported(s)) {
      esdf.fill_bytes(0xFF);
      const Stats cluster = time_reps(Backend::kCuda, reps, [&] {
        signed_edt(Backend::kCuda, occ.data(), esdf.data(), count, s, spec.resolution_m,
                   EdtMethod::kFusedCluster);
      });
      row("gpu signed EDT, fused cluster", cluster, voxels, voxels * 5.0 / (bw * 1e6));
      gpu_cluster = esdf.to_host();
#if AEROBATCH_WITH_CUDA
      // the A/B: the kernel's other forms (envs/esdf.h), each checked against the default
      for (const detail::NamedClusterVariant& v : detail::cluster_variants()) {
        if (!detail::cluster_packing_accepts(s, v.variant)) continue;
        if (!variant_keys.empty() && std::find(variant_keys.begin(), variant_keys.end(),
                                               std::string(v.key)) == variant_keys.end())
          continue;
        esdf.fill_bytes(0xFF);
        const Stats st = time_reps(Backend::kCuda, reps, [&] {
          detail::signed_edt_fused_cluster_cuda(occ.data(), esdf.data(), count, s,
                                                spec.resolution_m, v.variant);
        });
        row((std::string("gpu signed EDT, cluster, ") + v.label).c_str(), st, voxels,
            voxels * 5.0 / (bw * 1e6));
        const size_t m = first_mismatch(gpu_cluster, esdf.to_host());
        out[std::string("cluster_") + v.key + "_equals_cluster"] = m == gpu_cluster.size();
        std::printf("cluster %s == cluster bitwise: %s\n", v.key,
                    m == gpu_cluster.size() ? "yes" : "NO");
        if (m != gpu_cluster.size()) rc = 1;
      }
      if (phases) print_cluster_phases(occ.data(), esdf.data(), count, spec, out);
      // The default split by pass: the kernel stopped after pass 1 and after pass 2, each prefix
      // storing its planes as the full kernel stores the field (not the field: no check).
      // Differences between the rows are the passes' own time.
      for (int last = 1; last <= 2; ++last) {
        detail::ClusterVariant v = detail::cluster_default_variant(s);
        v.last_pass = last;
        const Stats st = time_reps(Backend::kCuda, reps, [&] {
          detail::signed_edt_fused_cluster_cuda(occ.data(), esdf.data(), count, s,
                                                spec.resolution_m, v);
        });
        row(last == 1 ? "gpu cluster default, pass 1 only" : "gpu cluster default, passes 1-2", st,
            voxels, voxels * 5.0 / (bw * 1e6));
      }
      for (int width : {1, 2}) {  // pass 2 in the other widths alone: its row less pass 1's
        detail::ClusterVariant v = detail::cluster_default_variant(s);
        v.pass2_width = width;
        v.last_pass = 2;
        if (!detail::cluster_packing_accepts(s, v)) continue;
        const Stats st = time_reps(Backend::kCuda, reps, [&] {
          detail::signed_edt_fused_cluster_cuda(occ.data(), esdf.data(), count, s,
                                                spec.resolution_m, v);
        });
        row(width == 2 ? "gpu cluster, passes 1-2, pass 2 pairs"
                       : "gpu cluster, passes 1-2, pass 2 rows",
            st, voxels, voxels * 5.0 / (bw * 1e6));
      }
#endif
    }
#if AEROBATCH_WITH_CUDA
    // The plane-runs kernel (a block a world, envs/esdf_runs.cu): the default, then without its
    // second pass, then at one block an SM alone; each checked bit for bit against the cluster
    // default, the worlds each left to its later passes counted.
    for (const detail::RunsVariant& v :
         {detail::RunsVariant{2, 0, true}, detail::RunsVariant{2, 0, false},
          detail::RunsVariant{1, 0, true}}) {
      if (gpu_cluster.empty() || !detail::plane_runs_edt_supported(s, v)) continue;
      esdf.fill_bytes(0xFF);
      detail::RunsCounts counts;
      const Stats st = time_reps(Backend::kCuda, reps, [&] {
        detail::signed_edt_plane_runs_cuda(occ.data(), esdf.data(), count, s, spec.resolution_m, v,
                                           &counts);
      });
      const std::string key = "runs_" + std::to_string(v.blocks_per_sm) + "sm" +
                              (v.blocks_per_sm == 2 && !v.second_pass ? "_alone" : "");
      const int slots = detail::plane_runs_layout(s, v).slots;
      row(("gpu signed EDT, plane runs, " + std::to_string(v.blocks_per_sm) + " an SM, " +
           std::to_string(slots) + " slots" +
           (v.blocks_per_sm == 2 ? (v.second_pass ? ", then 1 an SM" : ", alone") : ""))
              .c_str(),
          st, voxels, voxels * 5.0 / (bw * 1e6));
      const size_t m = first_mismatch(gpu_cluster, esdf.to_host());
      out[key + "_equals_cluster"] = m == gpu_cluster.size();
      out[key + "_worlds_one_an_sm"] = counts.one_an_sm;
      out[key + "_worlds_cluster"] = counts.cluster;
      std::printf(
          "plane runs (%s) == cluster bitwise: %s; worlds to 1 an SM %lld, to the cluster "
          "kernel %lld\n",
          key.c_str(), m == gpu_cluster.size() ? "yes" : "NO",
          static_cast<long long>(counts.one_an_sm), static_cast<long long>(counts.cluster));
      if (m != gpu_cluster.size()) rc = 1;
    }
#endif
    esdf.fill_bytes(0xFF);
    const Stats portable = time_reps(Backend::kCuda, reps, [&] {
      signed_edt(Backend::kCuda, occ.data(), esdf.data(), count, s, spec.resolution_m,
                 EdtMethod::kPortable);
    });
    // portable: occupancy read 3x, int32 pass 1 write + read, scratch write + read, float write
    row("gpu signed EDT, portable 3-pass", portable, voxels, voxels * 5.0 / (bw * 1e6));
    const std::vector<float> gpu_portable = esdf.to_host();
    if (!gpu_fused.empty()) {
      const size_t m = first_mismatch(gpu_fused, gpu_portable);
      out["fused_equals_portable"] = m == gpu_fused.size();
      std::printf("fused == portable bitwise on all %.0f voxels: %s\n", voxels,
                  m == gpu_fused.size() ? "yes" : "NO");
      if (m != gpu_fused.size()) {
        std::printf("  first mismatch at %zu: %.9g vs %.9g\n", m, double(gpu_fused[m]),
                    double(gpu_portable[m]));
        rc = 1;
      }
    } else {
      gpu_fused = gpu_portable;
    }
    if (!gpu_cluster.empty()) {
      const size_t m = first_mismatch(gpu_cluster, gpu_portable);
      out["cluster_equals_portable"] = m == gpu_cluster.size();
      std::printf("cluster == portable bitwise on all %.0f voxels: %s\n", voxels,
                  m == gpu_cluster.size() ? "yes" : "NO");
      if (m != gpu_cluster.size()) {
        std::printf("  first mismatch at %zu: %.9g vs %.9g\n", m, double(gpu_cluster[m]),
                    double(gpu_portable[m]));
        rc = 1;
      }
    }
  }

  // CPU baseline on a sub-batch (the same worlds 0 .. cpu_count-1)
  {
    const double voxels = double(cpu_count) * double(s.voxels());
    Buffer<uint8_t> occ(Backend::kCpu, int64_t(voxels));
    Buffer<float> esdf(Backend::kCpu, int64_t(voxels));
    const int cpu_reps = std::max(3, reps / 4);
    const Stats gen = time_reps(Backend::kCpu, cpu_reps, [&] {
      generate_occupancy(Backend::kCpu, spec, 0, cpu_count, occ.data());
    });
    row("cpu occupancy generation", gen, voxels, 0.0);
    esdf.fill_bytes(0xFF);
    const Stats edt = time_reps(Backend::kCpu, cpu_reps, [&] {
      signed_edt(Backend::kCpu, occ.data(), esdf.data(), cpu_count, s, spec.resolution_m);
    });
    row("cpu signed EDT", edt, voxels, 0.0);
    // the CPU default (the plane-runs passes where the batch has a world a thread) against the
    // portable passes, which must give the same bits
    const std::vector<float> cpu_default = esdf.to_host();
    esdf.fill_bytes(0xFF);
    const Stats portable = time_reps(Backend::kCpu, cpu_reps, [&] {
      signed_edt(Backend::kCpu, occ.data(), esdf.data(), cpu_count, s, spec.resolution_m,
                 EdtMethod::kPortable);
    });
    row("cpu signed EDT, portable passes", portable, voxels, 0.0);
    const size_t pm = first_mismatch(cpu_default, esdf.to_host());
    out["cpu_default_equals_portable"] = pm == cpu_default.size();
    out["cpu_default_is_plane_runs"] = detail::plane_runs_cpu_takes(s, cpu_count);
    std::printf("cpu default (%s) == portable bitwise: %s\n",
                detail::plane_runs_cpu_takes(s, cpu_count) ? "plane runs" : "portable",
                pm == cpu_default.size() ? "yes" : "NO");
    if (pm != cpu_default.size()) rc = 1;
    out["cpu_threads"] = describe_backend_location(false);
    std::printf("cpu backend: %s\n", describe_backend_location(false).c_str());
    if (!gpu_fused.empty()) {
      const std::vector<float> cpu = esdf.to_host();
      std::vector<float> gpu_head(gpu_fused.begin(), gpu_fused.begin() + cpu.size());
      const size_t m = first_mismatch(cpu, gpu_head);
      out["gpu_equals_cpu"] = m == cpu.size();
      std::printf("gpu == cpu bitwise on the first %lld worlds: %s\n",
                  static_cast<long long>(cpu_count), m == cpu.size() ? "yes" : "NO");
      if (m != cpu.size()) rc = 1;
    }
  }
  // what the cluster kernel's plane copies and searches do on these worlds
  // (bench/edt_search_model.h)
  if (model_worlds > 0) {
    std::vector<uint8_t> occ(static_cast<size_t>(model_worlds * s.voxels()));
    generate_occupancy(Backend::kCpu, spec, 0, model_worlds, occ.data());
    const bench::EdtSearchModel m = bench::edt_search_model(occ.data(), model_worlds, s);
    std::printf(
        "search model (CPU, %lld worlds): %d planes a block; planes copied in blocks %.1f %%, "
        "equal to the plane below %.1f %%\n",
        static_cast<long long>(model_worlds), m.planes_per_block,
        100.0 * m.planes_repeated_in_blocks, 100.0 * m.planes_repeated);
    std::printf(
        "search model: the warp's longest search, steps: pass 2 quads %.2f (floored %.2f), pass 3 "
        "pairs %.2f (floored %.2f)\n",
        m.pass2_quads_steps, m.pass2_quads_steps_floored, m.pass3_pairs_steps,
        m.pass3_pairs_steps_floored);
    out["search_model"] = {{"worlds", model_worlds},
                           {"planes_per_block", m.planes_per_block},
                           {"planes_repeated_in_blocks", m.planes_repeated_in_blocks},
                           {"planes_repeated", m.planes_repeated},
                           {"pass2_quads_warp_steps", m.pass2_quads_steps},
                           {"pass2_quads_warp_steps_floored", m.pass2_quads_steps_floored},
                           {"pass3_pairs_warp_steps", m.pass3_pairs_steps},
                           {"pass3_pairs_warp_steps_floored", m.pass3_pairs_steps_floored}};
  }
  std::ofstream(json_path) << out.dump(2) << "\n";
  return rc;
}
