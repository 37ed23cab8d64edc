// Batched edge checking: many edges over many envs of one ESDF batch in one launch, on either
// backend (a parallel_for, or on CUDA for large batches lanes that refill, with the same results:
// planners/edge_check_lanes.cu). Each edge is checked by check_edge() of planners/edge_trace.h,
// whose header states the guarantee (sound against the trilinear interpolant; against the voxel
// obstacle set when margin >= 0.26 voxel), what "blocked" means (slack < 1e-3 m, or the step budget
// exhausted) and what free_length_m means for a blocked edge. Results are functions of the
// unordered pair.
#pragma once

#include <cstdint>
#include <vector>

#include "envs/esdf_texture.h"
#include "host/backend.h"
#include "host/buffer.h"
#include "kernels/core/vec3.h"
#include "kernels/esdf/grid.h"
#include "kernels/trace/cell_bound.h"
#include "kernels/trace/esdf_brick_field.h"
#include "kernels/trace/esdf_corner_quads.h"

namespace aerobatch {

struct EdgeCheckParams {
  float robot_radius_m = 0.35f;
  float margin_m = 0.0f;
  int32_t max_steps = 512;
  // Each trace remembers the last cell it read (EsdfCellMemoField): the same results, bit for bit,
  // with fewer loads. Off only to time the two (bench_plan times both and compares them).
  bool cell_memo = true;
  // The cell-slope stride (kernels/trace/cell_slope.h): each sample also bounds how fast the
  // interpolant can fall along the edge inside its cell, from the cell's corner differences, and
  // the trace strides by that bound inside the cell and by the global one past it. The same
  // guarantee with fewer samples (2.68 instead of 4.30 an edge on dense forests, CPU count);
  // verdicts differ from the plain stride's only where a sample lands elsewhere on a grazing
  // edge. On the exact field, with or without the memo; not with bound, quads or texture.
  bool cell_slope = false;
  // Rounds of independent samples (planners/edge_probe.h): 2 or 3 a round, whose loads wait
  // together, instead of the march's chain of one sample after another; 0: the march. The same
  // guarantee for a free verdict, in fewer dependent rounds (1.98 instead of 4.30 an edge with 2,
  // dense forests, CPU count); the verdict comes first, so a blocked edge's free_length_m is a
  // certified prefix, not the distance to the obstacle (edge_probe.h). Verdicts differ from the
  // march's only on grazing edges. On the exact field, through the memo where cell_memo (the same
  // bits either way), each sample striding ahead by the cell slope where cell_slope; not with
  // bound, quads or texture; lane_blocks_per_sm 4 only.
  int32_t probe_points = 0;
  // With the worlds' cell bounds (envs/cell_bound.h): march on the 8-bit bounds while their slack
  // is at least bound_switch_m, the exact field below it. Same guarantee (a bound stride is never
  // longer than the exact one); verdicts and blocking points may differ from the exact march's
  // where a sample lands elsewhere (a few in 10^5 random edges disagree, bench/RESULTS.md).
  CellBoundBatchView bound;
  float bound_switch_m = 0.2f;
  // CUDA, batches of kLaneMinEdges or more: lanes that take the next edge when theirs ends,
  // advancing their traces this many steps a round (planners/edge_check_lanes.cu), instead of a
  // thread per edge whose warp waits for its longest trace. The same results, bit for bit; 0 is
  // a thread per edge (bench_plan times the two).
  int32_t lane_steps = 2;
  // CUDA, refilling lanes on the exact field with the memo (the default field): the resident
  // blocks of 256 threads an SM the kernel is compiled for, 4, 5, 6 or 8. More blocks cap its
  // registers (64, 48, 40, 32) and hide more latency at the price of spills. The same results.
  // With cell_slope only 4.
  int32_t lane_blocks_per_sm = 4;
  // CUDA, refilling lanes: launch this many blocks of 256 an SM (fewer warps than fit, each
  // taking edges until none are left); 0: as many as fit. The same results.
  int32_t lane_resident_blocks = 0;
  // CUDA, refilling lanes: each block takes its edges from its own contiguous share of the batch
  // (one counter a block) instead of all from one counter, so that the edges an SM holds at once
  // neighbour in the batch's order. For a batch ordered in space (by world, then by a small
  // region of the grid): its SM reads one part of one world at a time, which its L1 holds; on an
  // H200 10^8 such edges checked in 7.36 ms against 11.93 with one counter (bench/RESULTS.md,
  // session 27). For a batch in any other order it is slower (19 to 22 ms: every block samples
  // its own whole world, more worlds at once than L2 holds). The same results; the shares end
  // unevenly (a block does not help another). With lane_resident_blocks 0: a share a block
  // resident at once.
  bool lane_partition = false;
  // CUDA, refilling lanes: check a copy of the batch reordered by world, then by the cube of
  // lane_region_voxels voxels a side that holds each edge's first endpoint, each block on its own
  // share of it (as lane_partition), each result stored to its edge's place in the batch: an SM
  // then reads one small part of one world at a time, which its L1 holds
  // (planners/edge_region_order.h). Costs a counting sort and a copy of the batch (32 bytes an
  // edge of device memory while it runs). 0: the batch's order. The same results, bit for bit.
  int32_t lane_region_voxels = 0;
  // With the worlds' corner quads (envs/corner_quads.h) and no bounds: the exact march reads a
  // sample's corners as two 16-byte loads instead of eight floats. The same results, bit for bit.
  CornerQuadBatchView quads;
  // With the worlds' bricks (envs/esdf_bricks.h, built from these worlds) and neither bounds nor
  // quads: the exact march reads a cell's corners from the bricks, where they lie in fewer
  // sectors and lines. The same results, bit for bit, with or without the memo or the cell slope,
  // and with probe_points (through the memo); lane_blocks_per_sm 4 only.
  EsdfBrickBatchView bricks;
  // The fast mode (CUDA only, opt-in): trace the worlds' texture atlas (envs/esdf_texture.h, built
  // from these worlds), one filtered fetch a sample, lowered by the fetch's error bound (a few
  // millimetres: texture_error_bound_m, envs/esdf_texture.h). So a free verdict keeps the exact
  // march's guarantee against the interpolant; verdicts differ from the exact march's on grazing
  // edges, more of them blocked (bench/RESULTS.md). Always on the refilling lanes; not with bound
  // or quads.
  EsdfTextureView texture;
  float clearance_m() const { return robot_radius_m + margin_m; }
};

// Smaller batches run a thread per edge: the refilling kernel's counter costs an allocation.
constexpr int64_t kLaneMinEdges = 32768;

// Edges in the worlds' backend memory: a[i], b[i] endpoints, env[i] in [0, worlds.n_envs).
struct EdgeBatchView {
  const Vec3* a = nullptr;
  const Vec3* b = nullptr;
  const int32_t* env = nullptr;
  int64_t count = 0;
};

struct EdgeResultView {
  uint8_t* free = nullptr;           // 1 free, 0 blocked
  float* free_length_m = nullptr;    // see planners/edge_trace.h
  int32_t* samples = nullptr;        // distance queries
  int32_t* bound_samples = nullptr;  // march steps on the cell bounds (optional)
};

// Runs on `backend`; every pointer must live in that backend's memory. Throws InputError for a
// negative clearance or max_steps < 1. An env index out of range is checked on the host copy
// only by the host convenience overload below.
void check_edges(Backend backend, const EsdfBatchView& worlds, const EdgeBatchView& edges,
                 const EdgeResultView& out, const EdgeCheckParams& params);

struct EdgeResults {
  std::vector<uint8_t> free;
  std::vector<float> free_length_m;
  std::vector<int32_t> samples, bound_samples;
};

// Host convenience: copies the edges to `backend`, checks them, copies the results back.
EdgeResults check_edges_host(Backend backend, const EsdfBatchView& worlds,
                             const std::vector<Vec3>& a, const std::vector<Vec3>& b,
                             const std::vector<int32_t>& env, const EdgeCheckParams& params);

}  // namespace aerobatch
