// The batched exact signed Euclidean distance transform: occupancy in, signed ESDF in metres out,
// for every env of a batch in one call, on either backend.
//
// Conventions (README "Conventions"): voxel (i, j, k) is a cube of side resolution_m centred at
// origin + resolution_m * (i, j, k); the value is the distance to the obstacle surface (voxel
// faces), positive in free space, negative inside; nothing outside the grid is an obstacle; a
// world with no obstacle (or no free voxel) reads +cap (or -cap), cap = esdf_cap_m(shape, res).
#pragma once

#include <cstdint>
#include <vector>

#include "host/backend.h"
#include "host/buffer.h"
#include "kernels/esdf/grid.h"
#include "kernels/esdf/plane_runs.h"

namespace aerobatch {

enum class EdtMethod {
  kAuto,          // on CUDA the plane-runs kernel where the grid and buffers admit it, else the
                  // cluster kernel where the grid fits it, else the slab kernel, else the
                  // portable passes; on the CPU the plane-runs passes where a batch has a world
                  // a thread or more and nz <= 32, else the portable passes
  kPortable,      // three 1-D passes through device memory: the reference, on both backends
  kFused,         // CUDA only: one kernel, each world's x-slabs resident in shared memory
  kFusedCluster,  // CUDA only (sm_90): one thread-block cluster per world
  kFusedRuns,     // CUDA only (sm_90): a block per world, passes 1 and 2 on its computed planes
};

// The largest grid edge accepted: squared distances stay far inside int32.
constexpr int32_t kMaxGridEdge = 4096;

// occupancy: (n_envs, nz, ny, nx), nonzero = occupied; esdf: the same shape, written entirely.
// Both live in `backend`'s memory. Throws InputError for a shape or resolution out of range.
void signed_edt(Backend backend, const uint8_t* occupancy, float* esdf, int64_t n_envs,
                GridShape shape, float resolution_m, EdtMethod method = EdtMethod::kAuto);

// True when the fused CUDA kernel (slab, or cluster) handles this grid on the present device.
bool fused_edt_supported(GridShape shape);
bool fused_cluster_edt_supported(GridShape shape);
// The plane-runs kernel's needs: the grid (kernels/esdf/plane_runs.h), 16-byte aligned buffers.
bool fused_runs_edt_supported(GridShape shape, const uint8_t* occupancy, const float* esdf);

namespace detail {
// The plane-runs EDT on the CPU (envs/esdf_plane_runs_cpu.cpp): passes 1 and 2 on each world's
// computed planes only, a world a thread; nz <= 32. The portable passes' bits.
void signed_edt_plane_runs_cpu(const uint8_t* occupancy, float* esdf, int64_t n_envs,
                               GridShape shape, float resolution_m);
// Whether the CPU's kAuto takes it: nz <= 32 and a world a thread at least (a world a call would
// leave the other threads idle, where the portable passes share its lines among them).
bool plane_runs_cpu_takes(GridShape shape, int64_t n_envs);
}  // namespace detail

#if AEROBATCH_WITH_CUDA
namespace detail {
void signed_edt_fused_slab_cuda(const uint8_t* occupancy, float* esdf, int64_t n_envs,
                                GridShape shape, float resolution_m);
// The cluster kernel's forms (the defaults are EdtMethod::kFusedCluster; bench_esdf times the
// others beside it, tests/test_gpu_equivalence.cpp checks them all).
enum class ClusterZPass {
  kLocalColumns,   // one 16-byte bulk copy of whole z-columns into each block, then local search
  kRemoteVoxels,   // each voxel's search reads the other blocks' planes through DSMEM, one by one
  kLocalEnvelope,  // the same copy, then Meijster's envelope per z-column (a thread a column)
  kLocalPairs,     // the same copy, then the outward search on two neighbouring columns a thread
                   // as int16 halves (as pass2_width 2; the same shapes only)
};
// The fields' defaults are the form for any shape; cluster_default_variant picks the faster
// passes on int16 halves where the shape admits them.
struct ClusterVariant {
  // the envelope: 11.8 ms against the search's 13.5 for 4096 forest worlds on an H100, bitwise
  // equal (bench/RESULTS.md)
  ClusterZPass z_pass = ClusterZPass::kLocalEnvelope;
  int max_cluster = 8;    // blocks per world at most: 8 is portable, up to 16 on sm_90
  int blocks_per_sm = 0;  // 4 (kLocalPairs only): registers capped at 40 so that 4 blocks fit an
                          // SM where shared memory admits them (2 planes a block at 80 x 80);
                          // 0: no cap (46 to 56 registers, 3 blocks)
  bool stage_occupancy = true;  // the block's occupancy in one burst of 16-byte loads first
  bool pass1_tables = false;    // pass 1 from warp-uniform tables rather than scans (faster in
                                // every form timed; cluster_default_variant takes them)
  bool pass2_tiles = false;     // pass 2 a warp per 8 x 4 tile of a plane rather than per 32
                                // voxels of a row: 27 % fewer warp search steps on forests
  int pass2_width = 1;  // voxels a thread in pass 2: 1, or 2 or 4 x-neighbours as int16 halves
                        // (DPX min-plus; nx a multiple of it, nx^2 + ny^2 + nz^2 <= 16383)
  bool distance_table = false;  // stores read the metres of squared distances below 1024 from a
                                // table in shared memory (the same floats) instead of a sqrt each
  int last_pass = 3;  // 1 or 2: stop after that pass and store its values (timing only: not
                      // the field; bench_esdf times the prefixes to split the kernel by pass)
  // Session 19's five and the balance, exact on an H100 and each faster there (bench/RESULTS.md);
  // the packed default takes all of them, the other defaults none yet (untimed there):
  bool copy_repeated_planes = false;  // a plane with the occupancy of the plane below it in the
                                      // same block copies that plane's passes 1 and 2
  bool column_floors = false;         // kLocalPairs: searches also stop at their column's
                                      // floor + k^2 (packed_line_floors)
  bool paired_stores = false;  // kLocalPairs: a pair's two floats as one 8-byte store where the
                               // ESDF is 8-byte aligned
  bool pass3_table = false;    // kLocalPairs with column_floors: pass 3's stores read the metres of
                               // squared distances below 1024 from a table in plane2's space once
                               // the cluster has copied it, where distance_table's own space would
                               // cost a block an SM (3 to 2 at 80 x 80 x 24)
  bool copy_across_blocks = false;  // with copy_repeated_planes: a block's first plane may also
                                    // repeat the block below's last, read from there in pass 3
                                    // (squared distances below 0x4000, nz <= 32)
  bool pass1_fitted_words = false;  // pass 1 from the tables walks ceil(nx / 32) words of a row,
                                    // not 4 (three at nx 80)
  int pass3_width = 2;  // kLocalPairs: voxels a thread in pass 3, 2 (pairs) or 4 (quads: nx a
                        // multiple of 4; one 16-byte store with paired_stores where aligned)
  // with copy_across_blocks: the world's computed planes dealt to the cluster's blocks evenly
  // instead of each block computing its own (the cluster barrier before pass 3 waits for the
  // block with the most)
  bool balance_planes = false;
  // kLocalPairs with balance_planes, where each block computes a plane at most: each block
  // stores its plane's shares into the blocks that own them (asynchronous DSMEM stores counted by
  // the receiver's mbarrier) instead of the cluster waiting at a barrier and each block loading
  // its columns from the others; no cluster barrier before pass 3 (2.76 against 2.97 ms on an
  // H100, 2026-12-22)
  bool push_columns = false;
  // with balance_planes: a block finds which of its planes repeat the plane below by comparing
  // them in registers as one round of 16-byte loads brings them (its own planes and the plane
  // below), instead of staging them into shared memory first and comparing there, then the plane
  // below in device memory (two more rounds of loads)
  bool repeats_in_registers = false;
  // with push_columns and repeats_in_registers, where each block computes a plane at most: a
  // block with a computed plane of its own computes it, from the bytes it staged while comparing;
  // the blocks with none take the rest in turn and load theirs (the deal in turn loads every
  // block's plane again after the deal's barrier)
  bool own_planes_first = false;
  // with balance_planes, where the grid has room for it (ClusterLayout::deal_barrier_bytes): each
  // block stores its planes' repeat bits into every block's shared memory with st.async, counted
  // by the receiver's mbarrier (initialised at the start, under a cluster barrier whose wait comes
  // after the comparison), instead of a cluster barrier before the deal (a fence and a full wait)
  // and the cluster's words loaded from the other blocks
  bool deal_by_stores = false;
  // with push_columns: each block's shares pushed by the bulk-copy engine, a copy a receiving
  // block and plane, instead of 16-byte st.async stores by every thread
  bool bulk_pushes = false;
  // with push_columns, > 0: a block that computed no plane waits for its columns asleep for
  // about this many nanoseconds between tests of its mbarrier instead of spinning on try-waits
  // (16 % of the default's issued instructions on an H100, 2026-12-24)
  int idle_sleep_ns = 0;
  // timing only (kLocalPairs, blocks_per_sm 0, last_pass 3): device memory for
  // kClusterPhaseSlots values a block, the GPU's global nanosecond timer at the end of each
  // ClusterPhase as thread 0 of the block saw it (after a block barrier), and in the last slot
  // the block's computed planes plus 256 where the columns were pushed (bench_esdf --phases)
  long long* phase_clocks = nullptr;
};
// The phases phase_clocks marks, in the kernel's order.
enum class ClusterPhase {
  kStart,    // the block began
  kStaged,   // its occupancy staged and its repeated planes found
  kDealt,    // the world's computed planes dealt (balance_planes) and the block's staged
  kPass1,    // pass 1 done, and the deal's barrier passed
  kPass2,    // pass 2 done (and repeated planes copied)
  kColumns,  // the block's z-columns here: pushed to it, or gathered after the cluster barrier
  kPass3,    // pass 3 done
  kEnd,      // the cluster's last barrier passed
};
constexpr int kClusterPhases = 8;
constexpr int kClusterPhaseSlots = kClusterPhases + 1;
// env_list (device memory, n_envs entries; nullptr: worlds 0 .. n_envs - 1): the worlds of the
// batch at `occupancy` / `esdf` whose fields to compute, in any order (the z pass on pairs only,
// as the packed default has it).
void signed_edt_fused_cluster_cuda(const uint8_t* occupancy, float* esdf, int64_t n_envs,
                                   GridShape shape, float resolution_m,
                                   const ClusterVariant& variant = ClusterVariant(),
                                   const int32_t* env_list = nullptr);
// The blocks of a world's cluster for `v` on `shape` (0: the grid does not fit the kernel).
int cluster_blocks_per_world(GridShape shape, const ClusterVariant& v);
// The default form where the shape admits the passes on int16 halves: pass 1 from the tables on
// the row's words, pass 2 on quads, pass 3 on quads with column floors and its metres from a
// table, repeated planes copied (across blocks too) and the computed planes balanced over the
// cluster, vector stores where the ESDF is aligned.
inline ClusterVariant cluster_packed_default() {
  ClusterVariant d;
  d.pass2_width = d.pass3_width = 4;
  d.z_pass = ClusterZPass::kLocalPairs;
  d.pass1_tables = d.pass1_fitted_words = true;
  d.column_floors = d.copy_repeated_planes = d.copy_across_blocks = true;
  d.pass3_table = d.paired_stores = d.balance_planes = d.push_columns = true;
  d.repeats_in_registers = d.own_planes_first = d.deal_by_stores = d.bulk_pushes = true;
  return d;
}
// The default form for `shape`: pass 1 from the tables; pass 2 on quads and pass 3 on pairs of
// int16 halves where cluster_packing_accepts them, else the envelope z pass with pass 2 on pairs
// where nx is even, and the search z pass where the envelope's column stacks do not fit (nz > 255,
// or their shared memory); bitwise the same field whichever.
ClusterVariant cluster_default_variant(GridShape shape);
// Whether `v`'s passes on int16 halves (pass2_width 2 or 4, ClusterZPass::kLocalPairs) accept
// `shape`: nx a multiple of the voxels a thread takes, squared distances inside int16. True for a
// variant with none.
bool cluster_packing_accepts(GridShape shape, const ClusterVariant& v);
// Every form but the default, each with a short name (`key`, for JSON) and a label.
struct NamedClusterVariant {
  const char* key;
  const char* label;
  ClusterVariant variant;
};
inline std::vector<NamedClusterVariant> cluster_variants() {
  std::vector<NamedClusterVariant> v(27);
  v[0] = {"remote_z", "remote z", {}};
  v[0].variant.z_pass = ClusterZPass::kRemoteVoxels;
  v[1] = {"columns_z", "search z", {}};  // the default until the envelope was timed
  v[1].variant.z_pass = ClusterZPass::kLocalColumns;
  v[2] = {"cluster16", "<= 16 blocks", {}};
  v[2].variant.max_cluster = 16;
  v[3] = {"unstaged", "unstaged occ", {}};
  v[3].variant.stage_occupancy = false;
  v[4] = {"pass1_tables", "pass 1 tables", {}};
  v[4].variant.pass1_tables = true;
  v[5] = {"columns_tables", "search z + tables", {}};
  v[5].variant.z_pass = ClusterZPass::kLocalColumns;
  v[5].variant.pass1_tables = true;
  v[6] = {"pass2_tiles", "pass 2 tiles", {}};
  v[6].variant.pass2_tiles = true;
  v[7] = {"pass2_pairs", "pass 2 pairs", {}};
  v[7].variant.pass2_width = 2;
  v[8] = {"pass2_quads", "pass 2 quads", {}};
  v[8].variant.pass2_width = 4;
  v[9] = {"quads_tables", "pass 2 quads + tables", {}};
  v[9].variant.pass2_width = 4;
  v[9].variant.pass1_tables = true;
  v[10] = {"rows_envelope", "pass 2 rows, pass 3 envelope (the default until 2026-12-19)", {}};
  v[11] = {"distance_table", "distance table", {}};
  v[11].variant.distance_table = true;
  v[12] = {"quads_table", "pass 2 quads + distance table", {}};
  v[12].variant.pass2_width = 4;
  v[12].variant.distance_table = true;
  // the default (where it applies) with pass 1 by scans: the default before pass 1 from the
  // tables took 0.48 ms off it
  v[13] = {"quads_pairs_z", "pass 2 quads, pass 3 pairs, pass 1 scans (the default before)", {}};
  v[13].variant.pass2_width = 4;
  v[13].variant.z_pass = ClusterZPass::kLocalPairs;
  // the default (where it applies) before session 19's changes, with each of them, then with
  // all but one: the default holds all five and the balance (cluster_default_variant)
  const auto packed = [] {
    ClusterVariant d;
    d.pass2_width = 4;
    d.z_pass = ClusterZPass::kLocalPairs;
    d.pass1_tables = true;
    return d;
  };
  v[14] = {"packed_plain",
           "pass 2 quads, pass 3 pairs, pass 1 tables (the default until 2026-12-22)", packed()};
  v[15] = {"column_floors", "pass 3 with column floors", packed()};
  v[15].variant.column_floors = true;
  v[16] = {"repeated_planes", "repeated planes copied", packed()};
  v[16].variant.copy_repeated_planes = true;
  v[17] = {"floors_copies", "floors + copies + paired stores", packed()};
  v[17].variant.column_floors = true;
  v[17].variant.copy_repeated_planes = true;
  v[17].variant.paired_stores = true;
  v[18] = v[17];
  v[18].key = "across_blocks";
  v[18].label = "floors + copies, across blocks too";
  v[18].variant.copy_across_blocks = true;
  v[19] = v[17];
  v[19].key = "pass3_table";
  v[19].label = "floors + copies, pass 3 distance table";
  v[19].variant.pass3_table = true;
  // the default of 2026-12-22 where the shape admits it, then forms of it
  const auto current = cluster_packed_default;
  // unbalanced with 2 planes a block (12 blocks a world at nz 24, 51 KB of shared memory), at 3
  // blocks an SM (its registers) and at 4 (40 registers, some spilled): the cluster barrier
  // before pass 3 held 38 % of the unbalanced form's warp stall samples on an H100 (2026-12-22);
  // more blocks an SM did not hide it (5.5 and 6.0 ms against 4.6), dealing the planes evenly did
  v[20] = {"default16", "the unbalanced default, <= 16 blocks", current()};
  v[20].variant.balance_planes = false;
  v[20].variant.max_cluster = 16;
  v[21] = v[20];
  v[21].key = "default16_4sm";
  v[21].label = "the unbalanced default, <= 16 blocks, 4 blocks an SM";
  v[21].variant.blocks_per_sm = 4;
  v[22] = {"unbalanced",
           "the default, each block computing its own planes (the default until 2026-12-22)",
           current()};
  v[22].variant.balance_planes = false;
  v[23] = {"default_scans", "the default, pass 1 by scans", current()};
  v[23].variant.pass1_tables = false;
  // the default before pass 3 on quads and pass 1 on the row's words (3.47 ms against 3.25 on an
  // H100, 2026-12-22), and each of the two alone
  v[24] = {"pass3_pairs",
           "the default, pass 3 on pairs, pass 1 on 4 words (the default until "
           "2026-12-22)",
           current()};
  v[24].variant.pass3_width = 2;
  v[24].variant.pass1_fitted_words = false;
  v[25] = {"pairs_fitted", "the default, pass 3 on pairs", current()};
  v[25].variant.pass3_width = 2;
  v[26] = {"quads_4words", "the default, pass 1 on 4 words", current()};
  v[26].variant.pass1_fitted_words = false;
  // the columns gathered by loads after a cluster barrier (the default until 2026-12-22)
  v.push_back({"pull_columns", "the default, columns gathered after a cluster barrier", current()});
  v.back().variant.push_columns = false;
  // the default until 2026-12-24: the repeated planes found in staged bytes, the deal in turn
  // after a cluster barrier, the columns pushed by st.async
  v.push_back({"staged_repeats",
               "the default, repeats found in staged planes, the deal in turn, st.async pushes "
               "(the default until 2026-12-24)",
               current()});
  v.back().variant.repeats_in_registers = v.back().variant.own_planes_first = false;
  v.back().variant.deal_by_stores = v.back().variant.bulk_pushes = false;
  v.push_back({"dealt_in_turn", "the default, the computed planes dealt in turn", current()});
  v.back().variant.own_planes_first = false;
  v.push_back(
      {"deal_barrier", "the default, the deal's words read after a cluster barrier", current()});
  v.back().variant.deal_by_stores = false;
  v.push_back(
      {"stored_pushes", "the default, columns pushed by 16-byte st.async stores", current()});
  v.back().variant.bulk_pushes = false;
  v.push_back(
      {"idle_sleep", "the default, blocks without a plane asleep 256 ns a test", current()});
  v.back().variant.idle_sleep_ns = 256;
  v.push_back(
      {"idle_sleep_1us", "the default, blocks without a plane asleep 1 us a test", current()});
  v.back().variant.idle_sleep_ns = 1024;
  return v;
}
bool fused_slab_edt_supported(GridShape shape);

// The plane-runs kernel (envs/esdf_runs.cu): a block a world, passes 1 and 2 on the world's
// computed planes only, all of them in the block's shared memory.
struct RunsVariant {
  int blocks_per_sm = 2;    // 1 or 2: the shared memory a block takes is sized for as many an SM
  int max_slots = 0;        // > 0: at most this many computed planes a block, in either pass
                            // (tests: worlds with more go to the cluster kernel); 0: as many as fit
  bool second_pass = true;  // at 2 blocks an SM: the worlds with more computed planes than its
                            // slots go through the kernel at 1 an SM first, where it has more
};
// Where the plane-runs call sent the worlds that did not fit its first pass.
struct RunsCounts {
  int64_t one_an_sm = 0;  // to the second pass (RunsVariant::second_pass)
  int64_t cluster = 0;    // to the cluster kernel
};
plane_runs::RunsLayout plane_runs_layout(GridShape shape, const RunsVariant& v = RunsVariant());
bool plane_runs_edt_supported(GridShape shape, const RunsVariant& v = RunsVariant());
// occupancy 16-byte aligned, esdf too. Worlds with more computed planes than the layout's slots
// go through a second pass (RunsVariant::second_pass) and then the cluster kernel's default form,
// each one host synchronisation later; counts (optional) says how many went where.
void signed_edt_plane_runs_cuda(const uint8_t* occupancy, float* esdf, int64_t n_envs,
                                GridShape shape, float resolution_m,
                                const RunsVariant& v = RunsVariant(), RunsCounts* counts = nullptr);
}  // namespace detail
#endif

}  // namespace aerobatch
