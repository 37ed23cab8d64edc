// Benchmark: batched edge checks and the planner sweep.
//
// 1. Edge checks per second: --edges random edges of length up to 2 m over --worlds dense-forest
//    worlds (family forest, spacing 3.5), one check_edges call, median of --reps after a warm-up,
//    on the GPU when one is present and always on the CPU backend (the baseline); the GPU's
//    verdicts, free lengths and sample counts are compared with the CPU's bit for bit. Beside it
//    the ceiling of bench/field_gather.h: the same field samples, independent of each other.
// 2. The sweep: the 4 named maps x 3 planners x K seeds at --iters iterations, each cell one
//    batch (as `aerobatch sweep`), timed once per backend (K = --seeds, default 1000 on the GPU
//    and --cpu-seeds, default 40, on the CPU). On the GPU also fused: a map's 3 planners x K seeds
//    in one launch (plan_batch with a planner kind per problem), 4 launches instead of 12, and
//    each fused run compared with its per-cell run (cost, nodes, rewires, edge checks); the fused
//    sweep runs on both CUDA kernels (a warp per plan, a thread per plan), each with the tree
//    scans pruned by the node grid and by brute force (--scans), and compares them run by run.
// Prints a table and writes --json.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <omp.h>
#include "bench/bench_timing.h"
#include "bench/edge_footprint.h"
#include "bench/edge_warp_requests.h"
#include "bench/field_gather.h"
#include "bench/lane_lockstep.h"
#include "envs/cell_bound.h"
#include "envs/corner_quads.h"
#include "envs/esdf_bricks.h"
#include "envs/esdf_texture.h"
#include "envs/families/params.h"
#include "envs/maps/named_maps.h"
#include "envs/world_batch.h"
#include "host/device_info.h"
#include "planners/edge_check.h"
#if AEROBATCH_WITH_CUDA
#include "planners/edge_region_order.h"
#endif
#include "planners/rrt.h"

using namespace aerobatch;

namespace {

struct Edges {
  std::vector<Vec3> a, b;
  std::vector<int32_t> env;
};

// Edge i lies in world i % worlds (interleaved: neighbouring edges in different worlds, the
// worst case for the caches) or, with per_world > 0, in world min(i / per_world, worlds - 1)
// (grouped: a world's edges together, as a planner batch's checks of one env are).
Edges random_edges(int64_t n, int64_t worlds, const WorldSpec& spec, int64_t per_world) {
  std::mt19937_64 g(42);
  const Vec3 lo = spec.low_m(), hi = spec.high_m();
  std::uniform_real_distribution<float> ux(lo.x, hi.x), uy(lo.y, hi.y), uz(lo.z, hi.z),
      ud(-1.0f, 1.0f), ul(0.0f, 2.0f);
  Edges e;
  for (int64_t i = 0; i < n; ++i) {
    const Vec3 a = make_vec3(ux(g), uy(g), uz(g));
    Vec3 d = make_vec3(ud(g), ud(g), ud(g));
    const float len = norm(d);
    d = len > 0.0f ? d * (ul(g) / len) : d;
    e.a.push_back(a);
    e.b.push_back(a + d);
    e.env.push_back(int32_t(per_world > 0 ? std::min(i / per_world, worlds - 1) : i % worlds));
  }
  return e;
}

struct EdgeBench {
  bench::Stats stats;
  EdgeResults results;
  double samples_per_edge = 0.0, free_fraction = 0.0;
  // the mean over warps of 32 consecutive edges of the warp's longest trace: what a warp pays
  // for in lockstep, against samples_per_edge
  double warp_max_samples = 0.0;
  std::vector<bench::LaneLockstep> lane_lockstep;  // per 32 edges, in samples
  // the ceiling (bench/field_gather.h): each edge's own sample count, then the mean count on
  // every edge (no lane waits for a longer edge)
  bench::Stats gather_own_counts, gather_mean_count;
  int32_t mean_count = 0;
  // the checker without its one-cell memo (EdgeCheckParams::cell_memo), and whether its results
  // are the memo's bit for bit
  bench::Stats no_memo;
  bool no_memo_same = false;
  // CUDA: a thread per edge (EdgeCheckParams::lane_steps = 0) against the refilling lanes
  bench::Stats thread_per_edge;
  bool thread_per_edge_same = false;
  // CUDA: the lanes' kernel compiled for more resident blocks (EdgeCheckParams::
  // lane_blocks_per_sm: fewer registers, some spilled), and whether its results are the same
  struct BlocksForm {
    int blocks_per_sm = 0;
    bench::Stats stats;
    bool same = false;
  };
  std::vector<BlocksForm> lane_blocks;
  // CUDA: the default kernel launched as 1, 2 or 3 blocks an SM (EdgeCheckParams::
  // lane_resident_blocks) instead of the 4 that fit: whether fewer warps wait less for their loads
  std::vector<BlocksForm> resident_forms;
  // CUDA: each block on its own share of the batch (EdgeCheckParams::lane_partition), on the
  // batch as given and on the batch sorted by world and region of the first endpoint (the
  // results put back in the batch's order to compare): whether an SM that reads one part of one
  // world at a time hits its L1 more. blocks_per_sm 0: one counter (the default kernel).
  struct OrderForm {
    std::string order;
    int blocks_per_sm = 0;
    bench::Stats stats;
    bool same = false;
  };
  std::vector<OrderForm> partition_forms;
  double region_sort_ms = 0.0;  // the host's counting sort, for scale (not a GPU figure)
  // CUDA: the checker's own region order (EdgeCheckParams::lane_region_voxels, its sort and copy
  // timed with it) on the batch as given, and the sort and copy alone
  // (detail::order_edges_by_region_cuda)
  struct RegionForm {
    int32_t voxels = 0;
    bench::Stats stats, sort_and_copy;
    bool same = false;
  };
  std::vector<RegionForm> region_forms;
  // Forms as sound as the default but not its bits, timed with their samples an edge and their
  // verdicts against the default's: the cell-slope stride (EdgeCheckParams::cell_slope) on the
  // batch as given and host-sorted, and on CUDA the fast mode on the worlds' texture atlas
  // (EdgeCheckParams::texture, float and half; tests/test_plan_edges_texture.cpp) as given, in
  // the checker's region order and host-sorted
  struct VerdictForm {
    std::string form, order;
    double build_ms = 0.0;  // the atlas's, where the form has one
    bench::Stats stats;
    double samples_per_edge = 0.0;
    int64_t now_blocked = 0, now_free = 0;  // default free now blocked; default blocked now free
  };
  std::vector<VerdictForm> verdict_forms;
  // the exact march on corner quads (EdgeCheckParams::quads; 4x the worlds' field memory)
  double quads_build_ms = 0.0;
  bench::Stats quads;
  bool quads_same = false;
  // the exact march on the worlds' bricks (EdgeCheckParams::bricks; the field's memory again)
  double bricks_build_ms = 0.0;
  bench::Stats bricks;
  bool bricks_same = false;
  // the march on the 8-bit cell bounds (EdgeCheckParams::bound): its time, the field samples and
  // bound strides it takes, where its verdicts differ from the exact march's, and its results
  double bounds_build_ms = 0.0;
  bench::Stats bounded;
  double bounded_samples_per_edge = 0.0, bounded_strides_per_edge = 0.0;
  int64_t bounded_verdicts_differ = 0;
  EdgeResults bounded_results;
  // on the CPU: what the exact (memo) and bounded marches ask of memory (bench/edge_footprint.h)
  bench::EdgeFootprint exact_footprint, bounded_footprint;
  // on the CPU: the exact march's L1 requests warp by warp, in the edges' order and sorted in
  // space within each world (bench/edge_warp_requests.h)
  bench::EdgeOrderRequests warp_requests;
};

#if AEROBATCH_WITH_CUDA
std::string texture_name(TexturePrecision p) {
  return std::string("fast mode, texture ") + (p == TexturePrecision::kHalf ? "half" : "float");
}
#endif

// The permutation that orders edges by world, then by the box of the grid (region_voxels along x
// and y, region_z_voxels along z, 0: the grid's height) that holds the first endpoint (x
// fastest), then by index: a stable counting sort.
std::vector<int64_t> region_order(const Edges& e, int64_t worlds, const WorldSpec& spec,
                                  int32_t region_voxels, int32_t region_z_voxels) {
  const int32_t zv = region_z_voxels > 0 ? region_z_voxels : spec.shape.nz;
  const int64_t rx = (spec.shape.nx + region_voxels - 1) / region_voxels;
  const int64_t ry = (spec.shape.ny + region_voxels - 1) / region_voxels;
  const int64_t rz = (spec.shape.nz + zv - 1) / zv;
  const auto axis = [&](float p, float origin, int64_t regions, int32_t width) {
    const int64_t v = int64_t(std::floor((p - origin) / spec.resolution_m + 0.5f)) / width;
    return std::min(std::max<int64_t>(v, 0), regions - 1);
  };
  const size_t n = e.a.size();
  std::vector<int64_t> key(n), start(size_t(worlds * rx * ry * rz) + 1, 0), order(n);
  for (size_t i = 0; i < n; ++i) {
    key[i] = ((int64_t(e.env[i]) * rz + axis(e.a[i].z, spec.origin_m.z, rz, zv)) * ry +
              axis(e.a[i].y, spec.origin_m.y, ry, region_voxels)) *
                 rx +
             axis(e.a[i].x, spec.origin_m.x, rx, region_voxels);
    ++start[size_t(key[i]) + 1];
  }
  for (size_t k = 1; k < start.size(); ++k) start[k] += start[k - 1];
  for (size_t i = 0; i < n; ++i) order[size_t(start[size_t(key[i])]++)] = int64_t(i);
  return order;
}

EdgeBench bench_edges(Backend b, const WorldSpec& spec, int64_t worlds, const Edges& e, int reps,
                      int32_t region_voxels = 0, int32_t region_z_voxels = 0) {
  const WorldBatch batch = WorldBatch::generate(b, spec, 0, worlds);
  const int64_t n = int64_t(e.a.size());
  Buffer<Vec3> da = buffer_from_host(b, e.a), db = buffer_from_host(b, e.b);
  Buffer<int32_t> denv = buffer_from_host(b, e.env);
  Buffer<uint8_t> dfree(b, n);
  Buffer<float> dlen(b, n);
  Buffer<int32_t> dsamples(b, n);
  const EdgeCheckParams p;
  EdgeBench out;
  out.stats = bench::time_reps(b, reps, [&] {
    check_edges(b, batch.view(), EdgeBatchView{da.data(), db.data(), denv.data(), n},
                EdgeResultView{dfree.data(), dlen.data(), dsamples.data()}, p);
  });
  out.results.free = dfree.to_host();
  out.results.free_length_m = dlen.to_host();
  out.results.samples = dsamples.to_host();
  double s = 0.0, f = 0.0;
  for (int64_t i = 0; i < n; ++i) {
    s += out.results.samples[size_t(i)];
    f += out.results.free[size_t(i)];
  }
  out.samples_per_edge = s / double(n);
  double warp_max = 0.0;
  for (int64_t w = 0; w < n; w += 32) {
    int32_t m = 0;
    for (int64_t i = w; i < std::min(n, w + 32); ++i)
      m = std::max(m, out.results.samples[size_t(i)]);
    warp_max += m;
  }
  out.warp_max_samples = warp_max / double((n + 31) / 32);
  // a warp whose lanes take the next edge as soon as theirs ends, advancing `k` steps a round
  // (planners/edge_check_lanes.cu), simulated over the edges in index order: lockstep samples per
  // 32 edges (each round costs the most steps any lane takes in it) and rounds per 32 edges
  for (int32_t k : {1, 2, 4, 8})
    out.lane_lockstep.push_back(bench::simulate_refilling_lanes(out.results.samples, k));
  out.free_fraction = f / double(n);
  // another form of the checker: its time, and its results beside the default's, each edge
  // compared with the default's edge order[k] when `edges` is a copy of the batch in which edge k
  // is edge order[k] (the outputs poisoned first)
  struct Compared {
    bench::Stats stats;
    bool same = true;  // every verdict, free length and sample count the default's
    double samples_per_edge = 0.0;
    int64_t now_blocked = 0, now_free = 0;
  };
  const auto run_form = [&](const EdgeCheckParams& q, const EdgeBatchView* edges = nullptr,
                            const std::vector<int64_t>* order = nullptr) {
    dfree.fill_bytes(0xFF);
    const EdgeBatchView given{da.data(), db.data(), denv.data(), n};
    Compared c;
    c.stats = bench::time_reps(b, reps, [&] {
      check_edges(b, batch.view(), edges ? *edges : given,
                  EdgeResultView{dfree.data(), dlen.data(), dsamples.data()}, q);
    });
    const std::vector<uint8_t> got_free = dfree.to_host();
    const std::vector<float> got_len = dlen.to_host();
    const std::vector<int32_t> got_samples = dsamples.to_host();
    double samples = 0.0;
    for (size_t k = 0; k < size_t(n); ++k) {
      const size_t i = order ? size_t((*order)[k]) : k;
      samples += got_samples[k];
      c.same = c.same && got_free[k] == out.results.free[i] &&
               got_len[k] == out.results.free_length_m[i] &&
               got_samples[k] == out.results.samples[i];
      c.now_blocked += out.results.free[i] == 1 && got_free[k] == 0;
      c.now_free += out.results.free[i] == 0 && got_free[k] == 1;
    }
    c.samples_per_edge = samples / double(n);
    return c;
  };
  // a form that must give the default's bits
  const auto time_same = [&](const EdgeCheckParams& q, bench::Stats& time, bool& same,
                             const EdgeBatchView* edges = nullptr,
                             const std::vector<int64_t>* order = nullptr) {
    const Compared c = run_form(q, edges, order);
    time = c.stats;
    same = c.same;
  };
  // a form compared by its verdicts
  const auto time_verdicts = [&](const EdgeCheckParams& q, std::string form, std::string order_name,
                                 double build_ms = 0.0, const EdgeBatchView* edges = nullptr,
                                 const std::vector<int64_t>* order = nullptr) {
    const Compared c = run_form(q, edges, order);
    out.verdict_forms.push_back({std::move(form), std::move(order_name), build_ms, c.stats,
                                 c.samples_per_edge, c.now_blocked, c.now_free});
  };
  EdgeCheckParams slope = p;
  slope.cell_slope = true;
  time_verdicts(slope, "the cell-slope stride", "as given");
  // rounds of independent probes (EdgeCheckParams::probe_points), two rounds a lane's turn (the
  // lanes' default) and one
  const auto probes = [&](int32_t points, int32_t lane_steps, bool with_slope = false) {
    EdgeCheckParams q = p;
    q.probe_points = points;
    q.lane_steps = lane_steps;
    q.cell_slope = with_slope;
    return q;
  };
  for (const int32_t points : {2, 3})
    for (const bool with_slope_too : {false, true})
      time_verdicts(probes(points, p.lane_steps, with_slope_too),
                    "rounds of " + std::to_string(points) + " probes" +
                        (with_slope_too ? ", with the cell slope" : ""),
                    "as given");
  if (b == Backend::kCuda)
    time_verdicts(probes(2, 1), "rounds of 2 probes, a round a turn", "as given");
  for (const int32_t points : {2, 3}) {
    EdgeCheckParams q = probes(points, p.lane_steps);
    q.cell_memo = false;
    time_verdicts(q, "rounds of " + std::to_string(points) + " probes, no memo", "as given");
  }
  EdgeCheckParams plain = p;
  plain.cell_memo = false;
  time_same(plain, out.no_memo, out.no_memo_same);
  {
    const auto t0 = std::chrono::steady_clock::now();
    const CornerQuads quads(b, batch.view());
    out.quads_build_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    EdgeCheckParams qp = p;
    qp.quads = quads.view();
    time_same(qp, out.quads, out.quads_same);
  }
  // the worlds' bricks, kept for the host-sorted rows below
  const auto t_bricks = std::chrono::steady_clock::now();
  const EsdfBricks bricks(b, batch.view());
  out.bricks_build_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_bricks)
          .count();
  {
    EdgeCheckParams q = p;
    q.bricks = bricks.view();
    time_same(q, out.bricks, out.bricks_same);
    q.cell_slope = true;
    time_verdicts(q, "the cell-slope stride on bricks", "as given");
    for (const bool with_slope_too : {false, true}) {
      EdgeCheckParams r = probes(2, p.lane_steps, with_slope_too);
      r.bricks = bricks.view();
      time_verdicts(r,
                    std::string("rounds of 2 probes") +
                        (with_slope_too ? ", with the cell slope" : "") + " on bricks",
                    "as given");
    }
  }
  if (b == Backend::kCuda) {
    EdgeCheckParams one = p;
    one.lane_steps = 0;
    time_same(one, out.thread_per_edge, out.thread_per_edge_same);
    // the default kernel launched on fewer blocks an SM than fit (lane_resident_blocks), then
    // compiled for more (lane_blocks_per_sm: fewer registers, some spilled)
    for (const auto& [blocks, fewer] : std::vector<std::pair<int, bool>>{
             {1, true}, {2, true}, {3, true}, {5, false}, {6, false}, {8, false}}) {
      EdgeCheckParams q = p;
      (fewer ? q.lane_resident_blocks : q.lane_blocks_per_sm) = blocks;
      EdgeBench::BlocksForm form;
      form.blocks_per_sm = blocks;
      time_same(q, form.stats, form.same);
      (fewer ? out.resident_forms : out.lane_blocks).push_back(form);
    }
    for (int blocks : {2, 4}) {
      EdgeCheckParams q = p;
      q.lane_partition = true;
      q.lane_resident_blocks = blocks;
      EdgeBench::OrderForm form;
      form.order = "as given";
      form.blocks_per_sm = blocks;
      time_same(q, form.stats, form.same);
      out.partition_forms.push_back(form);
    }
#if AEROBATCH_WITH_CUDA
    for (const int32_t voxels : {6, 10}) {
      EdgeCheckParams q = p;
      q.lane_region_voxels = voxels;
      EdgeBench::RegionForm form;
      form.voxels = voxels;
      time_same(q, form.stats, form.same);
      const EdgeBatchView view{da.data(), db.data(), denv.data(), n};
      form.sort_and_copy = bench::time_reps(b, reps, [&] {
        const detail::RegionOrderedEdges sorted =
            detail::order_edges_by_region_cuda(batch.view(), view, voxels);
        (void)sorted;
      });
      out.region_forms.push_back(form);
    }
#endif
  }
#if AEROBATCH_WITH_CUDA
  // the texture atlases, kept for the host-sorted rows below
  std::vector<std::unique_ptr<EsdfTexture>> atlases;
  if (b == Backend::kCuda) {
    for (const TexturePrecision prec : {TexturePrecision::kFloat, TexturePrecision::kHalf}) {
      const auto t0 = std::chrono::steady_clock::now();
      atlases.push_back(std::make_unique<EsdfTexture>(batch.view(), prec));
      const double build_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      for (const int32_t voxels : {0, 6}) {
        EdgeCheckParams q = p;
        q.texture = atlases.back()->view();
        q.lane_region_voxels = voxels;
        time_verdicts(q, texture_name(prec),
                      voxels ? "in the checker's region order, cubes of 6 voxels" : "as given",
                      build_ms);
      }
    }
  }
#endif
  if (b == Backend::kCuda && region_voxels > 0) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<int64_t> order =
        region_order(e, worlds, spec, region_voxels, region_z_voxels);
    out.region_sort_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    Edges sorted;
    sorted.a.reserve(size_t(n));
    sorted.b.reserve(size_t(n));
    sorted.env.reserve(size_t(n));
    for (const int64_t i : order) {
      sorted.a.push_back(e.a[size_t(i)]);
      sorted.b.push_back(e.b[size_t(i)]);
      sorted.env.push_back(e.env[size_t(i)]);
    }
    Buffer<Vec3> sa = buffer_from_host(b, sorted.a), sb = buffer_from_host(b, sorted.b);
    Buffer<int32_t> senv = buffer_from_host(b, sorted.env);
    const EdgeBatchView sorted_view{sa.data(), sb.data(), senv.data(), n};
    const std::string label = "sorted by world and region of " + std::to_string(region_voxels) +
                              " x " + std::to_string(region_voxels) + " x " +
                              (region_z_voxels > 0 ? std::to_string(region_z_voxels) : "all") +
                              " voxels";
    for (int blocks : {0, 1, 2, 4}) {
      EdgeCheckParams q = p;
      q.lane_partition = blocks > 0;
      q.lane_resident_blocks = blocks;
      EdgeBench::OrderForm form;
      form.order = label;
      form.blocks_per_sm = blocks;
      time_same(q, form.stats, form.same, &sorted_view, &order);
      out.partition_forms.push_back(form);
    }
    // the sound forms on the sorted batch, a share a block
    const std::string shares = label + ", a share a block, 4 blocks an SM";
    EdgeCheckParams sorted_slope = slope;
    sorted_slope.lane_partition = true;
    sorted_slope.lane_resident_blocks = 4;
    {  // the march on bricks there: the default's bits, then the slope's verdicts
      EdgeCheckParams q = p;
      q.lane_partition = true;
      q.lane_resident_blocks = 4;
      q.bricks = bricks.view();
      EdgeBench::OrderForm form;
      form.order = label + ", on bricks";
      form.blocks_per_sm = 4;
      time_same(q, form.stats, form.same, &sorted_view, &order);
      out.partition_forms.push_back(form);
      q.cell_slope = true;
      time_verdicts(q, "the cell-slope stride on bricks", shares, 0.0, &sorted_view, &order);
      EdgeCheckParams r = probes(2, p.lane_steps);
      r.lane_partition = true;
      r.lane_resident_blocks = 4;
      r.bricks = bricks.view();
      time_verdicts(r, "rounds of 2 probes on bricks", shares, 0.0, &sorted_view, &order);
    }
    time_verdicts(sorted_slope, "the cell-slope stride", shares, 0.0, &sorted_view, &order);
    for (const bool with_slope_too : {false, true}) {
      EdgeCheckParams q = probes(2, p.lane_steps, with_slope_too);
      q.lane_partition = true;
      q.lane_resident_blocks = 4;
      time_verdicts(
          q, std::string("rounds of 2 probes") + (with_slope_too ? ", with the cell slope" : ""),
          shares, 0.0, &sorted_view, &order);
    }
#if AEROBATCH_WITH_CUDA
    for (const auto& atlas : atlases) {
      EdgeCheckParams q = sorted_slope;
      q.cell_slope = false;
      q.texture = atlas->view();
      time_verdicts(q, texture_name(atlas->precision()), shares, 0.0, &sorted_view, &order);
    }
#endif
  }
  {
    const auto t0 = std::chrono::steady_clock::now();
    const CellBounds bounds(b, batch.view(), 1.0f / 16.0f);
    out.bounds_build_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    EdgeCheckParams bp = p;
    bp.bound = bounds.view();
    Buffer<int32_t> dstrides(b, n);
    const EdgeResultView rv{dfree.data(), dlen.data(), dsamples.data(), dstrides.data()};
    out.bounded = bench::time_reps(b, reps, [&] {
      check_edges(b, batch.view(), EdgeBatchView{da.data(), db.data(), denv.data(), n}, rv, bp);
    });
    EdgeResults& br = out.bounded_results;
    br.free = dfree.to_host();
    br.free_length_m = dlen.to_host();
    br.samples = dsamples.to_host();
    br.bound_samples = dstrides.to_host();
    double bs = 0.0, bst = 0.0;
    for (int64_t i = 0; i < n; ++i) {
      bs += br.samples[size_t(i)];
      bst += br.bound_samples[size_t(i)];
      out.bounded_verdicts_differ += br.free[size_t(i)] != out.results.free[size_t(i)];
    }
    out.bounded_samples_per_edge = bs / double(n);
    out.bounded_strides_per_edge = bst / double(n);
    if (b == Backend::kCpu) {
      out.exact_footprint = bench::edge_footprint(batch.view(), e.a, e.b, e.env, p);
      out.bounded_footprint = bench::edge_footprint(batch.view(), e.a, e.b, e.env, bp);
      out.warp_requests = bench::edge_warp_requests(batch.view(), e.a, e.b, e.env, p);
    }
  }
  // the exact results back in place for the gather's sample counts
  dsamples = buffer_from_host(b, out.results.samples);
  Buffer<float> dsum(b, n);
  const EdgeBatchView view{da.data(), db.data(), denv.data(), n};
  out.gather_own_counts = bench::time_reps(b, reps, [&] {
    bench::gather_field_along_edges(b, batch.view(), view, dsamples.data(), 0, dsum.data());
  });
  out.mean_count = std::max(1, int32_t(out.samples_per_edge + 0.5));
  out.gather_mean_count = bench::time_reps(b, reps, [&] {
    bench::gather_field_along_edges(b, batch.view(), view, nullptr, out.mean_count, dsum.data());
  });
  return out;
}

struct SweepBench {
  double total_ms = 0.0;
  int64_t plans = 0;
  int64_t iterations = 0;
  std::vector<std::pair<std::string, int64_t>> collectives;  // kLockstep only, by operation
  nlohmann::json cells = nlohmann::json::array();
  std::vector<PlanStats> stats;  // map-major, then planner, then seed
};

constexpr PlannerKind kKinds[3] = {PlannerKind::kRrt, PlannerKind::kRrtStar,
                                   PlannerKind::kInformed};

bool same_run(const PlanStats& a, const PlanStats& b) {
  return a.success == b.success && a.cost_m == b.cost_m && a.nodes == b.nodes &&
         a.rewires == b.rewires && a.edge_checks == b.edge_checks &&
         a.distance_queries == b.distance_queries;
}

// The shuffle, vote, redux and match instructions WarpTeam (planners/rrt_warp.cu) issues for one
// of the emulated warp's operations (LockstepWarp::op_name): syncs cost none, the scans and the
// binary search five rounds of shuffles.
double warp_instructions_of(const std::string& op) {
  if (op == "sync") return 0.0;
  if (op == "inclusive_sum" || op == "segment_of") return 5.0;
  if (op == "rank_of" || op == "ballot" || op == "reduce_min" || op == "broadcast" ||
      op == "shfl" || op == "shfl(float)" || op == "peers")
    return 1.0;
  throw std::logic_error("bench_plan: no warp instruction count for the lockstep operation " + op);
}

// One launch per map: every planner x seed of the map together.
SweepBench bench_sweep_fused(Backend b, int64_t seeds, int32_t iters, bool k_nearest,
                             PlanKernel kernel, bool node_grid, bool cell_memo) {
  SweepBench out;
  for (NamedMap m : all_named_maps()) {
    const MapWorld w = build_named_map(b, m);
    std::vector<PlanProblem> problems;
    std::vector<PlannerKind> kinds;
    for (PlannerKind k : kKinds)
      for (int64_t s = 0; s < seeds; ++s) {
        problems.push_back(problem_for_map(w, 1000 + uint64_t(s)));
        kinds.push_back(k);
      }
    PlannerParams p;
    p.iterations = iters;
    p.k_nearest = k_nearest;
    p.node_grid = node_grid;
    p.cell_memo = cell_memo;
    const PlanBatchResult r = plan_batch(b, w.view(), problems, p, kinds, kernel);
    out.total_ms += r.wall_ms;
    out.plans += int64_t(problems.size());
    if (out.collectives.empty())
      out.collectives = r.lockstep_collectives;
    else
      for (size_t o = 0; o < out.collectives.size(); ++o)
        out.collectives[o].second += r.lockstep_collectives[o].second;
    for (const PlanResult& run : r.runs) {
      out.stats.push_back(run.stats);
      out.iterations += run.stats.iterations;
    }
    out.cells.push_back({{"map", named_map_name(m)},
                         {"planners", "rrt,rrtstar,informed"},
                         {"seeds", seeds},
                         {"ms", r.wall_ms}});
    std::printf("  %-8s %-14s fused %-8s %-5s%s %6lld plans %10.1f ms %8.3f ms/plan\n",
                backend_name(b), named_map_name(m),
                kernel == PlanKernel::kThread     ? "thread"
                : kernel == PlanKernel::kLockstep ? "lockstep"
                                                  : "warp",
                node_grid ? "grid" : "brute", cell_memo ? " memo" : "",
                static_cast<long long>(problems.size()), r.wall_ms,
                r.wall_ms / double(problems.size()));
  }
  return out;
}

SweepBench bench_sweep(Backend b, int64_t seeds, int32_t iters, bool k_nearest) {
  SweepBench out;
  for (NamedMap m : all_named_maps()) {
    const MapWorld w = build_named_map(b, m);
    std::vector<PlanProblem> problems;
    for (int64_t s = 0; s < seeds; ++s) problems.push_back(problem_for_map(w, 1000 + uint64_t(s)));
    for (PlannerKind k : kKinds) {
      PlannerParams p;
      p.iterations = iters;
      p.k_nearest = k_nearest;
      const PlanBatchResult r = plan_batch(b, w.view(), problems, params_for(k, p));
      for (const PlanResult& run : r.runs) out.stats.push_back(run.stats);
      out.total_ms += r.wall_ms;
      out.plans += seeds;
      out.cells.push_back({{"map", named_map_name(m)},
                           {"planner", planner_name(k)},
                           {"seeds", seeds},
                           {"ms", r.wall_ms}});
      std::printf("  %-8s %-14s %-9s %6lld plans %10.1f ms %8.3f ms/plan\n", backend_name(b),
                  named_map_name(m), planner_name(k), static_cast<long long>(seeds), r.wall_ms,
                  r.wall_ms / double(seeds));
    }
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_plan: batched edge checks and the planner sweep"};
  int64_t edges = 1 << 20, cpu_edges = 1 << 18, worlds = 64, seeds = 1000, cpu_seeds = 40;
  int reps = 20, iters = 4000;
  std::string json_path = "bench_plan.json";
  bool skip_sweep = false;
  std::string gpu_sweep = "both";
  std::string kernels = "both";
  std::string edge_order = "both";
  int32_t region_voxels = 10, region_z_voxels = 0;
  app.add_option("--edges", edges, "edges on the GPU");
  app.add_option("--cpu-edges", cpu_edges, "edges on the CPU baseline");
  app.add_option("--worlds", worlds, "dense-forest worlds the edges are spread over");
  app.add_option("--reps", reps, "timed repetitions of the edge check");
  app.add_option("--seeds", seeds, "seeds per sweep cell on the GPU");
  app.add_option("--cpu-seeds", cpu_seeds, "seeds per sweep cell on the CPU");
  app.add_option("--iters", iters, "planner iterations");
  app.add_flag("--no-sweep", skip_sweep, "edge checks only");
  app.add_option("--gpu-sweep", gpu_sweep,
                 "GPU sweep forms: cells (a launch per map x planner), fused (a launch per map) "
                 "or both (default; compared run by run)")
      ->check(CLI::IsMember({"cells", "fused", "both"}));
  app.add_option("--edge-order", edge_order,
                 "edges interleaved over the worlds, grouped by world, or both (default)")
      ->check(CLI::IsMember({"interleaved", "grouped", "both"}));
  app.add_option("--region-voxels", region_voxels,
                 "GPU rows on the edges sorted by world and region of this many voxels along x "
                 "and y (default 10; 0 skips them)")
      ->check(CLI::Range(0, 4096));
  app.add_option("--region-z-voxels", region_z_voxels,
                 "the regions' height in voxels (default 0: the grid's)")
      ->check(CLI::Range(0, 4096));
  app.add_option("--kernels", kernels,
                 "fused GPU sweep: warp (a warp per plan, the default kernel), thread (a thread "
                 "per plan) or both, compared run by run")
      ->check(CLI::IsMember({"warp", "thread", "both"}));
  std::string scans = "both";
  app.add_option("--scans", scans,
                 "fused GPU sweep: the tree scans pruned by the node grid (grid, the default), "
                 "brute force (brute) or both, compared run by run")
      ->check(CLI::IsMember({"grid", "brute", "both"}));
  std::string warp_blocks = "8";
  app.add_option("--warp-blocks", warp_blocks,
                 "fused GPU sweep, warp kernel with the grid: 8 blocks an SM (64 registers, "
                 "spilled; the default), 6 (80 registers, spilled less), 4 (128 registers), 3 "
                 "(168 registers, no spill), both (8 and 6) or all four")
      ->check(CLI::IsMember({"6", "8", "4", "3", "both", "all"}));
  std::string warp_queue = "on";
  app.add_option("--warp-queue", warp_queue,
                 "fused GPU sweep, warp kernel with the grid: warps take plans from a counter "
                 "(on, the default) rather than a plan per warp of the grid (off), or both, in "
                 "every launch-bound form asked for")
      ->check(CLI::IsMember({"off", "on", "both"}));
  std::string near_checks = "chunked";
  app.add_option("--near-checks", near_checks,
                 "fused GPU sweep, warp kernel with the grid: RRT*'s near-set edges checked a "
                 "warp's worth at once (chunked, the default), one at a time (serial) or both")
      ->check(CLI::IsMember({"chunked", "serial", "both"}));
  std::string near_set = "ball";
  app.add_option("--near-set", near_set,
                 "sweep: RRT*'s near set, the r(n) ball (the default) or the k(n) nearest "
                 "(k-nearest), for every form and the CPU baseline alike")
      ->check(CLI::IsMember({"ball", "k-nearest"}));
  bool cpu_lockstep = false;
  app.add_flag("--cpu-lockstep", cpu_lockstep,
               "also the CPU's fused sweep on the one-thread kernel and on the warp kernel's "
               "body on emulated warps (PlanKernel::kLockstep), compared run by run: what the "
               "emulation costs");
  bool plan_memo = false;
  app.add_flag("--plan-memo", plan_memo,
               "fused GPU sweep: also the warp kernel with the grid tracing its edges through the "
               "one-cell memo (PlannerParams::cell_memo; the same results)");
  app.add_option("--json", json_path, "JSON output");
  CLI11_PARSE(app, argc, argv);

  WorldSpec spec;
  spec.family = Family::kForest;  // spacing 3.5: the prototype's dense forest
  spec.seed = 1;
  validate_world_spec(spec);
  const bool gpu = cuda_available();
  const DeviceInfo dev = device_info();
  int rc = 0;  // 1 when a comparison fails
  nlohmann::json out;
  out["device"] = dev.present ? dev.name : "none";
  out["cpu"] = describe_backend_location(false);
  out["cpu_threads"] = omp_get_max_threads();
  std::printf("bench_plan: device %s; cpu %s, %d threads\n",
              dev.present ? dev.name.c_str() : "none", describe_backend_location(false).c_str(),
              omp_get_max_threads());

  std::printf("\nedge checks (random edges <= 2 m, %lld dense-forest worlds, clearance 0.35 m)\n",
              static_cast<long long>(worlds));
  std::printf("%-20s %10s %10s %10s %10s %14s %10s %8s\n", "backend, order", "edges", "median ms",
              "min ms", "max ms", "edges/s", "samples/e", "free");
  nlohmann::json edge_json = nlohmann::json::array();
  auto row = [&](const std::string& name, const std::string& order, int64_t n, const EdgeBench& r) {
    const double rate = double(n) / (r.stats.median_ms * 1e-3);
    std::printf("%-20s %10lld %10.3f %10.3f %10.3f %14.4g %10.2f %7.1f%%\n",
                (name + " " + order).c_str(), static_cast<long long>(n), r.stats.median_ms,
                r.stats.min_ms, r.stats.max_ms, rate, r.samples_per_edge, 100.0 * r.free_fraction);
    // the gather ceiling in field samples per second, beside the checker's own sample rate
    const double samples = r.samples_per_edge * double(n);
    const double check_sps = samples / (r.stats.median_ms * 1e-3);
    const double own_sps = samples / (r.gather_own_counts.median_ms * 1e-3);
    const double mean_sps =
        double(r.mean_count) * double(n) / (r.gather_mean_count.median_ms * 1e-3);
    std::printf(
        "  field samples/s: checker %.4g; ceiling, independent samples, own counts %.4g "
        "(%.3f ms), %d on every edge %.4g (%.3f ms); checker at %.0f %% of the first\n",
        check_sps, own_sps, r.gather_own_counts.median_ms, r.mean_count, mean_sps,
        r.gather_mean_count.median_ms, 100.0 * check_sps / own_sps);
    std::printf(
        "  lockstep: %.2f samples for the longest of 32 consecutive edges, %.2fx the mean\n",
        r.warp_max_samples, r.warp_max_samples / r.samples_per_edge);
    for (const auto& t : r.lane_lockstep)
      std::printf(
          "    lanes refilled as their edges end, %d steps a round: %.2f lockstep samples and %.1f "
          "rounds per 32 edges, %.2fx the mean\n",
          t.steps_a_round, t.lockstep_steps, t.rounds, t.lockstep_steps / r.samples_per_edge);
    if (r.thread_per_edge.median_ms > 0) {
      std::printf(
          "  a thread per edge (lanes not refilled): %.3f ms (%.4g edges/s), results the "
          "same: %s\n",
          r.thread_per_edge.median_ms, double(n) / (r.thread_per_edge.median_ms * 1e-3),
          r.thread_per_edge_same ? "yes" : "NO");
      if (!r.thread_per_edge_same) rc = 1;
    }
    for (const auto* forms : {&r.resident_forms, &r.lane_blocks})
      for (const EdgeBench::BlocksForm& f : *forms) {
        std::printf("  lanes %s %d blocks an SM: %.3f ms (%.4g edges/s), results the same: %s\n",
                    forms == &r.resident_forms ? "launched as" : "compiled for", f.blocks_per_sm,
                    f.stats.median_ms, double(n) / (f.stats.median_ms * 1e-3),
                    f.same ? "yes" : "NO");
        if (!f.same) rc = 1;
      }
    for (const EdgeBench::OrderForm& f : r.partition_forms) {
      std::printf(
          "  lanes on edges %s, %s: %.3f ms (%.4g edges/s), results the same: %s\n",
          f.order.c_str(),
          f.blocks_per_sm == 0
              ? "one counter"
              : ("a share a block, " + std::to_string(f.blocks_per_sm) + " blocks an SM").c_str(),
          f.stats.median_ms, double(n) / (f.stats.median_ms * 1e-3), f.same ? "yes" : "NO");
      if (!f.same) rc = 1;
    }
    for (const EdgeBench::RegionForm& f : r.region_forms) {
      std::printf(
          "  lanes on a copy in region order, cubes of %d voxels (lane_region_voxels; sort, copy "
          "and stores through the index included): %.3f ms (%.4g edges/s), results the same: %s; "
          "the sort and copy alone %.3f ms\n",
          f.voxels, f.stats.median_ms, double(n) / (f.stats.median_ms * 1e-3),
          f.same ? "yes" : "NO", f.sort_and_copy.median_ms);
      if (!f.same) rc = 1;
    }
    if (r.region_sort_ms > 0)
      std::printf("  (the host's counting sort by world and region: %.0f ms, one thread)\n",
                  r.region_sort_ms);
    for (const EdgeBench::VerdictForm& f : r.verdict_forms) {
      char built[48] = "";
      if (f.build_ms > 0.0)
        std::snprintf(built, sizeof built, " (atlas built in %.1f ms)", f.build_ms);
      std::printf(
          "  %s%s, edges %s: %.3f ms (%.4g edges/s), %.2f samples an edge; of the default's "
          "verdicts %lld free now blocked, %lld blocked now free\n",
          f.form.c_str(), built, f.order.c_str(), f.stats.median_ms,
          double(n) / (f.stats.median_ms * 1e-3), f.samples_per_edge,
          static_cast<long long>(f.now_blocked), static_cast<long long>(f.now_free));
    }
    std::printf("  without the cell memo: %.3f ms (%.4g edges/s), results the same: %s\n",
                r.no_memo.median_ms, double(n) / (r.no_memo.median_ms * 1e-3),
                r.no_memo_same ? "yes" : "NO");
    if (!r.no_memo_same) rc = 1;
    std::printf(
        "  on corner quads (built in %.1f ms): %.3f ms (%.4g edges/s), results the same: %s\n",
        r.quads_build_ms, r.quads.median_ms, double(n) / (r.quads.median_ms * 1e-3),
        r.quads_same ? "yes" : "NO");
    if (!r.quads_same) rc = 1;
    std::printf("  on bricks (built in %.1f ms): %.3f ms (%.4g edges/s), results the same: %s\n",
                r.bricks_build_ms, r.bricks.median_ms, double(n) / (r.bricks.median_ms * 1e-3),
                r.bricks_same ? "yes" : "NO");
    if (!r.bricks_same) rc = 1;
    std::printf(
        "  bounded march: %.3f ms (%.4g edges/s), %.2f field samples and %.2f bound strides an "
        "edge; verdicts differ from the exact march on %lld edges; bounds built in %.1f ms\n",
        r.bounded.median_ms, double(n) / (r.bounded.median_ms * 1e-3), r.bounded_samples_per_edge,
        r.bounded_strides_per_edge, static_cast<long long>(r.bounded_verdicts_differ),
        r.bounds_build_ms);
    edge_json.push_back({{"backend", name},
                         {"order", order},
                         {"edges", n},
                         {"median_ms", r.stats.median_ms},
                         {"min_ms", r.stats.min_ms},
                         {"max_ms", r.stats.max_ms},
                         {"edges_per_s", rate},
                         {"samples_per_edge", r.samples_per_edge},
                         {"warp_max_samples_per_edge", r.warp_max_samples},
                         {"free_fraction", r.free_fraction},
                         {"gather_own_counts_median_ms", r.gather_own_counts.median_ms},
                         {"gather_mean_count", r.mean_count},
                         {"gather_mean_count_median_ms", r.gather_mean_count.median_ms},
                         {"no_memo_median_ms", r.no_memo.median_ms},
                         {"no_memo_same", r.no_memo_same},
                         {"thread_per_edge_median_ms", r.thread_per_edge.median_ms},
                         {"thread_per_edge_same", r.thread_per_edge_same},
                         {"quads_build_ms", r.quads_build_ms},
                         {"quads_median_ms", r.quads.median_ms},
                         {"quads_same", r.quads_same},
                         {"bricks_build_ms", r.bricks_build_ms},
                         {"bricks_median_ms", r.bricks.median_ms},
                         {"bricks_same", r.bricks_same},
                         {"bounded_median_ms", r.bounded.median_ms},
                         {"bounded_samples_per_edge", r.bounded_samples_per_edge},
                         {"bounded_strides_per_edge", r.bounded_strides_per_edge},
                         {"bounded_verdicts_differ", r.bounded_verdicts_differ},
                         {"bounds_build_ms", r.bounds_build_ms}});
    for (const EdgeBench::BlocksForm& f : r.resident_forms)
      edge_json.back()["resident_blocks"].push_back(
          {{"blocks_per_sm", f.blocks_per_sm}, {"median_ms", f.stats.median_ms}, {"same", f.same}});
    for (const EdgeBench::OrderForm& f : r.partition_forms)
      edge_json.back()["partition_forms"].push_back({{"order", f.order},
                                                     {"blocks_per_sm", f.blocks_per_sm},
                                                     {"median_ms", f.stats.median_ms},
                                                     {"same", f.same}});
    for (const EdgeBench::RegionForm& f : r.region_forms)
      edge_json.back()["region_order"].push_back(
          {{"region_voxels", f.voxels},
           {"median_ms", f.stats.median_ms},
           {"same", f.same},
           {"sort_and_copy_median_ms", f.sort_and_copy.median_ms}});
    for (const EdgeBench::VerdictForm& f : r.verdict_forms)
      edge_json.back()["verdict_forms"].push_back({{"form", f.form},
                                                   {"order", f.order},
                                                   {"build_ms", f.build_ms},
                                                   {"median_ms", f.stats.median_ms},
                                                   {"samples_per_edge", f.samples_per_edge},
                                                   {"now_blocked", f.now_blocked},
                                                   {"now_free", f.now_free}});
    for (const EdgeBench::BlocksForm& f : r.lane_blocks)
      edge_json.back()["lane_blocks"].push_back(
          {{"blocks_per_sm", f.blocks_per_sm}, {"median_ms", f.stats.median_ms}, {"same", f.same}});
  };
  for (const std::string order : {"interleaved", "grouped"}) {
    if (edge_order != "both" && edge_order != order) continue;
    // the CPU's edges are the first of the GPU's (same stream, same world of each index)
    const int64_t per_world = order == "grouped" ? (edges + worlds - 1) / worlds : 0;
    const Edges cpu_set = random_edges(cpu_edges, worlds, spec, per_world);
    const EdgeBench cpu = bench_edges(Backend::kCpu, spec, worlds, cpu_set, reps);
    row("cpu", order, cpu_edges, cpu);
    // the footprints, and what they come to at the GPU's edge count: past L1 when no edge shares
    // a sector with another, and from DRAM when L2 holds a world while its edges run
    for (const bool bnd : {false, true}) {
      const bench::EdgeFootprint& fp = bnd ? cpu.bounded_footprint : cpu.exact_footprint;
      const double past_l1_gb = fp.sectors_per_edge * 32.0 * double(edges) / 1e9;
      const double dram_mb = fp.sectors_per_world * 32.0 * double(worlds) / 1e6;
      std::printf(
          "  footprint, %s march (%lld edges over %lld worlds replayed): requested %.0f B of "
          "corners + %.1f B of codes an edge; %.1f distinct sectors an edge alone, %.0f KB a "
          "world; %lld edges: %.1f GB past L1 if no edge shares a sector, %.0f MB of worlds\n",
          bnd ? "bounded" : "exact", static_cast<long long>(fp.edges),
          static_cast<long long>(fp.worlds), fp.float_bytes_per_edge, fp.code_bytes_per_edge,
          fp.sectors_per_edge, fp.sectors_per_world * 32.0 / 1024.0, static_cast<long long>(edges),
          past_l1_gb, dram_mb);
      std::printf(
          "    its corners: %.2f lines an edge in the field's rows; in bricks %.2f sectors and "
          "%.2f "
          "lines an edge\n",
          fp.lines_per_edge, fp.brick_sectors_per_edge, fp.brick_lines_per_edge);
      out[std::string("edge_footprint_") + (bnd ? "bounded_" : "exact_") + order] = {
          {"edges_replayed", fp.edges},
          {"worlds_replayed", fp.worlds},
          {"requested_corner_bytes_per_edge", fp.float_bytes_per_edge},
          {"requested_code_bytes_per_edge", fp.code_bytes_per_edge},
          {"sectors_per_edge_alone", fp.sectors_per_edge},
          {"sectors_per_world", fp.sectors_per_world},
          {"lines_per_edge_alone", fp.lines_per_edge},
          {"brick_sectors_per_edge_alone", fp.brick_sectors_per_edge},
          {"brick_lines_per_edge_alone", fp.brick_lines_per_edge},
          {"gpu_edges_past_l1_gb", past_l1_gb},
          {"gpu_worlds_mb", dram_mb}};
    }
    {
      const bench::EdgeOrderRequests& wr = cpu.warp_requests;
      for (const bool sorted : {false, true}) {
        const bench::EdgeWarpRequests& q = sorted ? wr.sorted : wr.given;
        std::printf(
            "  warp requests, exact march, 32 edges in lockstep, %s: %.2f load requests, %.2f "
            "lines, %.2f sectors an edge\n",
            sorted ? "sorted in space within each world" : "in the batch's order",
            q.requests_per_edge, q.lines_per_edge, q.sectors_per_edge);
        out[std::string("edge_warp_requests_") + (sorted ? "sorted_" : "given_") + order] = {
            {"edges", q.edges},
            {"requests_per_edge", q.requests_per_edge},
            {"lines_per_edge", q.lines_per_edge},
            {"sectors_per_edge", q.sectors_per_edge}};
      }
    }
    if (!gpu) continue;
    const Edges gpu_set = random_edges(edges, worlds, spec, per_world);
    const EdgeBench g =
        bench_edges(Backend::kCuda, spec, worlds, gpu_set, reps, region_voxels, region_z_voxels);
    row("cuda", order, edges, g);
    bool same = true;
    for (size_t i = 0; i < cpu_set.a.size() && same; ++i)
      same = g.results.free[i] == cpu.results.free[i] &&
             g.results.free_length_m[i] == cpu.results.free_length_m[i] &&
             g.results.samples[i] == cpu.results.samples[i];
    std::printf("gpu == cpu bitwise on the first %lld %s edges: %s\n",
                static_cast<long long>(cpu_edges), order.c_str(), same ? "yes" : "NO");
    out["edges_gpu_equals_cpu_" + order] = same;
    if (!same) rc = 1;
    bool bounded_same = true;
    const EdgeResults &gb = g.bounded_results, &cb = cpu.bounded_results;
    for (size_t i = 0; i < cpu_set.a.size() && bounded_same; ++i)
      bounded_same = gb.free[i] == cb.free[i] && gb.free_length_m[i] == cb.free_length_m[i] &&
                     gb.samples[i] == cb.samples[i] && gb.bound_samples[i] == cb.bound_samples[i];
    std::printf("bounded march gpu == cpu bitwise on the first %lld %s edges: %s\n",
                static_cast<long long>(cpu_edges), order.c_str(), bounded_same ? "yes" : "NO");
    out["bounded_edges_gpu_equals_cpu_" + order] = bounded_same;
    if (!bounded_same) rc = 1;
  }
  out["edge_checks"] = edge_json;

  if (!skip_sweep) {
    const bool k_nearest = near_set == "k-nearest";
    std::printf("\nsweep: 4 maps x 3 planners, %d iterations, near set: %s\n", iters,
                near_set.c_str());
    out["near_set"] = near_set;
    nlohmann::json sweeps = nlohmann::json::array();
    auto add = [&](Backend b, int64_t k) {
      const SweepBench s = bench_sweep(b, k, iters, k_nearest);
      std::printf("%-8s total %lld plans in %.1f ms: %.1f plans/s\n", backend_name(b),
                  static_cast<long long>(s.plans), s.total_ms,
                  double(s.plans) / (s.total_ms * 1e-3));
      sweeps.push_back({{"backend", backend_name(b)},
                        {"seeds", k},
                        {"iters", iters},
                        {"plans", s.plans},
                        {"total_ms", s.total_ms},
                        {"plans_per_s", double(s.plans) / (s.total_ms * 1e-3)},
                        {"cells", s.cells}});
      return s;
    };
    add(Backend::kCpu, cpu_seeds);
    if (cpu_lockstep) {
      const SweepBench thread = bench_sweep_fused(Backend::kCpu, cpu_seeds, iters, k_nearest,
                                                  PlanKernel::kThread, true, false);
      const SweepBench lockstep = bench_sweep_fused(Backend::kCpu, cpu_seeds, iters, k_nearest,
                                                    PlanKernel::kLockstep, true, false);
      bool same = thread.stats.size() == lockstep.stats.size();
      for (size_t i = 0; same && i < thread.stats.size(); ++i)
        same = same_run(lockstep.stats[i], thread.stats[i]);
      int64_t collectives = 0;
      double warp_instructions = 0.0;
      nlohmann::json by_op = nlohmann::json::object();
      for (const auto& [op, count] : lockstep.collectives) {
        collectives += count;
        warp_instructions += double(count) * warp_instructions_of(op);
        by_op[op] = count;
      }
      const double iterations = double(lockstep.iterations);
      std::printf(
          "cpu      fused thread   %lld plans in %.1f ms; lockstep %.1f ms (%.1fx); equal: %s; "
          "%.2f collectives an iteration (%lld iterations):",
          static_cast<long long>(thread.plans), thread.total_ms, lockstep.total_ms,
          lockstep.total_ms / thread.total_ms, same ? "yes" : "NO",
          double(collectives) / iterations, static_cast<long long>(lockstep.iterations));
      for (const auto& [op, count] : lockstep.collectives)
        if (count > 0) std::printf(" %s %.2f", op.c_str(), double(count) / iterations);
      std::printf(
          "\n         that is %.1f shuffle, vote, redux and match instructions an iteration on a "
          "warp\n",
          warp_instructions / iterations);
      for (const auto* s : {&thread, &lockstep})
        sweeps.push_back({{"backend", "cpu"},
                          {"fused", true},
                          {"kernel", s == &thread ? "thread" : "lockstep"},
                          {"seeds", cpu_seeds},
                          {"iters", iters},
                          {"plans", s->plans},
                          {"total_ms", s->total_ms},
                          {"iterations", s->iterations},
                          {"collectives", s == &lockstep ? collectives : 0},
                          {"collectives_by_op", s == &lockstep ? by_op : nlohmann::json::object()},
                          {"warp_instructions", s == &lockstep ? warp_instructions : 0.0},
                          {"equal", same},
                          {"cells", s->cells}});
      if (!same) rc = 1;
    }
    if (gpu) {
      SweepBench per_cell;
      if (gpu_sweep != "fused") per_cell = add(Backend::kCuda, seeds);
      // the fused sweep per kernel; the first one run is what the others are compared with
      struct Form {
        std::string name;
        PlanKernel kernel;
        bool node_grid;
        const char* blocks_per_sm = "8";      // AEROBATCH_WARP_BLOCKS_PER_SM for the warp kernel
        const char* near_checks = "chunked";  // AEROBATCH_NEAR_CHECKS for the warp kernel
        bool cell_memo = false;
        const char* queue = "on";  // AEROBATCH_WARP_QUEUE for the warp kernel
      };
      std::vector<Form> fused_kernels;
      for (const char* k : {"warp", "thread"}) {
        if (kernels != "both" && kernels != k) continue;
        const PlanKernel kernel =
            std::string(k) == "warp" ? PlanKernel::kWarp : PlanKernel::kThread;
        // the launch-bound forms of the warp kernel asked for; the serial near checks on the
        // first of them
        std::vector<const char*> blocks;
        for (const char* b : {"8", "6", "4", "3"})
          if (warp_blocks == b || warp_blocks == "all" ||
              (warp_blocks == "both" && (std::string(b) == "8" || std::string(b) == "6")))
            blocks.push_back(b);
        if (scans != "brute" && kernel == PlanKernel::kThread)
          fused_kernels.push_back({std::string(k) + " grid", kernel, true});
        if (scans != "brute" && kernel == PlanKernel::kWarp)
          for (const char* b : blocks) {
            if (std::string(b) == "8" && near_checks == "serial") continue;
            const std::string suffix = std::string(b) == "8" ? "" : std::string(" ") + b + "/SM";
            if (warp_queue != "on")
              fused_kernels.push_back(
                  {std::string(k) + " grid" + suffix, kernel, true, b, "chunked", false, "off"});
            if (warp_queue != "off")
              fused_kernels.push_back({std::string(k) + " grid queue" + suffix, kernel, true, b,
                                       "chunked", false, "on"});
          }
        if (scans != "brute" && kernel == PlanKernel::kWarp && near_checks != "chunked")
          fused_kernels.push_back(
              {std::string(k) + " grid serial", kernel, true, blocks.front(), "serial"});
        if (scans != "brute" && kernel == PlanKernel::kWarp && plan_memo)
          fused_kernels.push_back(
              {std::string(k) + " grid memo", kernel, true, "8", "chunked", true});
        if (scans != "grid") fused_kernels.push_back({std::string(k) + " brute", kernel, false});
      }
      std::vector<PlanStats> first;
      for (const Form& form : fused_kernels) {
        if (gpu_sweep == "cells") break;
        const std::string& kname = form.name;
        setenv("AEROBATCH_WARP_BLOCKS_PER_SM", form.blocks_per_sm, 1);
        setenv("AEROBATCH_NEAR_CHECKS", form.near_checks, 1);
        setenv("AEROBATCH_WARP_QUEUE", form.queue, 1);
        const SweepBench fused = bench_sweep_fused(Backend::kCuda, seeds, iters, k_nearest,
                                                   form.kernel, form.node_grid, form.cell_memo);
        unsetenv("AEROBATCH_WARP_BLOCKS_PER_SM");
        unsetenv("AEROBATCH_NEAR_CHECKS");
        unsetenv("AEROBATCH_WARP_QUEUE");
        const bool vs_cells = gpu_sweep == "both";
        bool same = true;
        const std::vector<PlanStats>& ref = vs_cells ? per_cell.stats : first;
        if (vs_cells || !first.empty()) {
          same = fused.stats.size() == ref.size();
          for (size_t i = 0; same && i < ref.size(); ++i) same = same_run(fused.stats[i], ref[i]);
        }
        const bool compared = vs_cells || !first.empty();
        const char* against = vs_cells ? "per-cell" : fused_kernels.front().name.c_str();
        std::printf("%-8s fused %-11s total %lld plans in %.1f ms: %.1f plans/s; equal to %s: %s\n",
                    "cuda", kname.c_str(), static_cast<long long>(fused.plans), fused.total_ms,
                    double(fused.plans) / (fused.total_ms * 1e-3), compared ? against : "-",
                    compared ? (same ? "yes" : "NO") : "not compared");
        sweeps.push_back({{"backend", "cuda"},
                          {"fused", true},
                          {"kernel", kname},
                          {"seeds", seeds},
                          {"iters", iters},
                          {"plans", fused.plans},
                          {"total_ms", fused.total_ms},
                          {"plans_per_s", double(fused.plans) / (fused.total_ms * 1e-3)},
                          {"compared_with", compared ? nlohmann::json(against) : nlohmann::json()},
                          {"equal", compared ? nlohmann::json(same) : nlohmann::json()},
                          {"cells", fused.cells}});
        if (compared && !same) rc = 1;
        if (first.empty()) first = fused.stats;
      }
    }
    out["sweep"] = sweeps;
  }
  std::ofstream(json_path) << out.dump(2) << "\n";
  std::printf("wrote %s\n", json_path.c_str());
  return rc;
}
