// The fused CUDA signed EDT, cluster form (EdtMethod::kFusedCluster, the CUDA default where the
// grid fits and the plane-runs kernel, envs/esdf_runs.cu, does not, and that kernel's last
// fallback; bitwise equal to the portable passes on a GPU run): one thread-block cluster per
// world. Each block of the cluster owns a few z-planes in shared memory; passes 1 (x) and 2 (y)
// stay inside a plane. For pass 3 (z) each block then gathers whole z-columns of its share of the
// plane from the cluster's blocks through distributed shared memory, in 16-byte copies, and
// searches them locally: a per-voxel search through DSMEM is one dependent remote load per step,
// and that latency, not memory, set the first form's time (bench/RESULTS.md). Device memory sees
// the occupancy read once and the float ESDF written once: the single-pass memory floor.
//
// Why an outward search rather than Meijster's envelope (as the portable passes use): a line's
// envelope is a serial chain of dependent shared-memory operations, and the slab kernel, a block
// of 8 warps per SM each thread owning a long line, hid none of that latency (72x the memory
// floor). Here every voxel is its own thread of work: the exact minimum over the line,
// f(p) + (u - p)^2, searched outward from u and stopped once (u - p)^2 alone reaches the best
// value found. The result is the same integer as the envelope's, so the floats are bit-identical
// to the portable passes (tests/test_gpu_equivalence.cpp). The cost grows with the distances (an
// empty world scans whole lines), and lanes of a warp wait for its longest search. For pass 3
// the envelope came back: z-columns are short (24 voxels) and a thread per column with 36 warps
// per SM hides its chain, so kLocalEnvelope is the default form (11.8 ms against the search's
// 13.5 on an H100, bench/RESULTS.md); passes 1 and 2 keep the search. Where the grid admits
// passes on int16 halves the searches run on quads of voxels instead (the default since
// 2026-12-19, kernels/esdf/edt_pair_search.h), and the default form adds what cluster_packed_
// default (envs/esdf.h) lists: the world's computed planes dealt evenly over the blocks and,
// where each block computes one at most, the columns pushed to their owners by bulk copies
// (the block's own share by asynchronous DSMEM stores) instead of gathered after a cluster
// barrier; the deal itself needs no cluster barrier either (ClusterVariant::deal_by_stores).
//
// Shared memory per block, uint16 per voxel, bit 15 = occupied, bits 0-14 = the squared distance
// (voxels^2) to the nearest voxel of the other class so far, clamped to no_seed (or EdtPair16's
// encoding, which keeps bit 15 as the class, where the next pass runs on int16 halves):
//   line1  [plane][y][x]: after pass 1 (along x)
//   plane2 [plane][y][x]: after pass 2 (along y); read by the whole cluster for pass 3
//   columns [z][share]: line1's space reused for pass 3, the z-columns of the block's share
// The push form keeps line1's space for the columns from the start: pass 1 writes into plane2's
// space past the occupancy staged there (ClusterLayout::push_line1_elems).
#include <cooperative_groups.h>
#include <cuda_runtime.h>
#include <cuda/ptx>

#include <algorithm>
#include <string>

#include "envs/edt_plane_passes.cuh"
#include "envs/esdf.h"
#include "host/cuda_check.h"
#include "host/device_info.h"
#include "kernels/core/cluster_shared.h"
#include "kernels/esdf/cluster_layout.h"
#include "kernels/esdf/cluster_planes.h"
#include "kernels/esdf/edt_line.h"
#include "kernels/esdf/edt_pair_search.h"

namespace aerobatch {

namespace {

namespace cg = cooperative_groups;
using cluster_planes::BalancedPlanes;
using cluster_planes::clear_at_or_below;
using cluster_planes::ComputedUnits;
using detail::ClusterZPass;
using edt_cluster::cluster_layout;
using edt_cluster::ClusterLayout;
using edt_cluster::kDistanceTable;
using edt_cluster::kMaxNoSeed;
using edt_cluster::kMaxRowWords;
using edt_cluster::kThreads;
using edt_cluster::round_up8;
using edt_passes::entry;
using edt_passes::kOccupiedBit;
using edt_passes::pack_metres;
using edt_passes::SignedMetres;

constexpr int kPortableCluster = 8;            // the cluster size every sm_90 device accepts
constexpr int kTileX = 8, kTileY = 4;          // pass 2's warp tiles (ClusterVariant::pass2_tiles)
constexpr int kPairTileX = 8, kQuadTileX = 4;  // pass 2 packed: tiles of 8 pairs, of 4 quads

// Whether the `bytes` bytes at `mine` (shared memory, 16-byte aligned) equal those at `other`
// (shared memory, or device memory read through the read-only cache where kOtherGlobal); the same
// on every thread of the block.
template <bool kOtherGlobal>
__device__ bool block_bytes_equal(const uint8_t* mine, const uint8_t* other, int bytes) {
  const auto load = [](const uint4* p) {
    if constexpr (kOtherGlobal)
      return __ldg(p);
    else
      return *p;
  };
  bool differs = false;
  if (bytes % 16 == 0 && reinterpret_cast<uintptr_t>(other) % 16 == 0) {
    for (int i = threadIdx.x; i < bytes / 16; i += kThreads) {
      const uint4 a = reinterpret_cast<const uint4*>(mine)[i];
      const uint4 b = load(reinterpret_cast<const uint4*>(other) + i);
      differs |= ((a.x ^ b.x) | (a.y ^ b.y) | (a.z ^ b.z) | (a.w ^ b.w)) != 0;
    }
  } else {
    for (int i = threadIdx.x; i < bytes; i += kThreads)
      differs |= mine[i] != (kOtherGlobal ? __ldg(other + i) : other[i]);
  }
  return !__syncthreads_or(differs);
}

// Bit p (1 <= p < planes <= 32) set: the block's plane p holds the occupancy of plane p - 1, from
// the staged bytes. Passes 1 and 2 of such a plane are those of the nearest plane below it whose
// bit is clear, copied rather than computed: every plane of a forest or a maze below its tops, of
// an empty or a full world. The same value on every thread.
__device__ uint32_t repeated_planes(const uint8_t* staged, int planes, int plane_bytes) {
  uint32_t repeats = 0;
  for (int p = 1; p < planes; ++p) {
    const uint8_t* mine = staged + p * plane_bytes;
    if (block_bytes_equal<false>(mine, mine - plane_bytes, plane_bytes)) repeats |= 1u << p;
  }
  return repeats;
}

__device__ __forceinline__ bool repeated(uint32_t repeats, int p) { return (repeats >> p) & 1u; }

// The entry a plane that repeats the block below's last plane holds at its position 0, in place
// of values (ClusterVariant::copy_across_blocks): no entry of a computed plane has bit 14 set
// where squared distances stay below 0x4000 (kPairMaxNoSeed).
constexpr uint16_t kRemotePlane = 0x4000;

// Each repeated plane of `planes` (planes of `plane` entries) from the nearest computed plane
// below it; the caller synchronises before the copies are read.
__device__ void copy_repeated_planes(uint16_t* planes, int n_planes, int plane, uint32_t repeats) {
  if (repeats == 0) return;  // the same on every thread
  __syncthreads();           // the computed planes are complete
  for (int p = 1; p < n_planes; ++p) {
    if (!repeated(repeats, p)) continue;
    const int from = clear_at_or_below(repeats, p);
    if (from < 0)
      continue;  // it repeats the block below's plane (ClusterVariant::copy_across_blocks)
    const uint16_t* src = planes + from * plane;
    uint16_t* dst = planes + p * plane;
    if (plane % 8 == 0) {
      for (int i = threadIdx.x; i < plane / 8; i += kThreads)
        reinterpret_cast<uint4*>(dst)[i] = reinterpret_cast<const uint4*>(src)[i];
    } else {
      for (int i = threadIdx.x; i < plane; i += kThreads) dst[i] = src[i];
    }
  }
}

// Until the transaction bytes the mbarrier at `barrier` expects (phase 0) have all arrived, with
// cluster-scope acquire. A wait of 2^24 tries (a second or more, where a cluster takes tens of
// microseconds) means bytes that never come: a fault reported at the launch, not a hang.
__device__ __forceinline__ void wait_bounded(uint64_t* barrier) {
  for (uint32_t tries = 0; !cuda::ptx::mbarrier_try_wait_parity(
           cuda::ptx::sem_acquire, cuda::ptx::scope_cluster, barrier, 0u);)
    if (++tries == 1u << 24) __trap();
}

// wait_bounded for a block that will wait long (ClusterVariant::idle_sleep_ns: one that computed
// no plane waits about 14 us for its columns): a test every `ns` nanoseconds or so, asleep in
// between, so that its warps leave the issue slots to the blocks still computing instead of
// spinning on try-waits.
__device__ __forceinline__ void wait_sleeping(uint64_t* barrier, uint32_t ns) {
  for (uint32_t tries = 0; !cuda::ptx::mbarrier_test_wait_parity(
           cuda::ptx::sem_acquire, cuda::ptx::scope_cluster, barrier, 0u);) {
    if (++tries == 1u << 24) __trap();
    __nanosleep(ns);
  }
}

// The mbarrier's memory back to plain shared memory, once no thread waits on it.
__device__ __forceinline__ void invalidate_mbarrier(uint64_t* barrier) {
  asm volatile(
      "mbarrier.inval.shared::cta.b64 [%0];" ::"r"(uint32_t(__cvta_generic_to_shared(barrier)))
      : "memory");
}

// Bit p (0 <= p < planes <= kMaxPlanes) set: plane z0 + p of the world (`world`, 16-byte
// aligned, planes of plane_bytes, a multiple of 16) holds the bytes of the plane below it (never
// plane 0). Each thread's 16-byte words of planes z0 - 1 .. z0 + planes - 1 are all in flight
// before it compares any: one round of loads, where staging and comparing in shared memory took
// three (the block's planes, then the plane below in device memory). Where `keep`, the block's
// planes also go to `staged` (shared memory) for pass 1. `word`: a shared word nothing else uses
// until every thread has returned. The same value on every thread. Not inlined: inlined, it took
// the kernel from 56 registers to 80 (2 blocks an SM instead of 3), for reasons ptxas keeps.
template <int kMaxPlanes>
__device__ __noinline__ uint32_t repeats_in_registers(const uint8_t* world, int z0, int planes,
                                                      int plane_bytes, uint8_t* staged, bool keep,
                                                      uint32_t* word) {
  if (threadIdx.x == 0) *word = 0u;
  const uint4* from = reinterpret_cast<const uint4*>(world);
  uint4* to = reinterpret_cast<uint4*>(staged);
  const int units = plane_bytes / 16;
  uint32_t differs = 0;
#pragma unroll 1  // once or twice a thread (400 words a plane at 80 x 80, 384 threads)
  for (int i = threadIdx.x; i < units; i += kThreads) {
    uint4 v[kMaxPlanes + 1];  // v[p]: plane z0 - 1 + p
#pragma unroll
    for (int p = 0; p <= kMaxPlanes; ++p)
      if (p <= planes && z0 - 1 + p >= 0) v[p] = __ldg(from + (z0 - 1 + p) * units + i);
#pragma unroll
    for (int p = 1; p <= kMaxPlanes; ++p) {
      if (p > planes) break;
      if (keep) to[(p - 1) * units + i] = v[p];
      const uint4 a = v[p], b = v[p - 1];
      if (z0 + p >= 2 && ((a.x ^ b.x) | (a.y ^ b.y) | (a.z ^ b.z) | (a.w ^ b.w)) != 0)
        differs |= 1u << (p - 1);
    }
  }
  __syncthreads();  // the word is 0
  differs = __reduce_or_sync(0xFFFFFFFFu, differs);
  if ((threadIdx.x & 31) == 0 && differs != 0) atomicOr(word, differs);
  __syncthreads();
  const uint32_t repeats = bits_below(planes) & ~*word;
  return z0 == 0 ? repeats & ~1u : repeats;
}

// ClusterVariant::own_planes_first: the plane block `rank` computes (-1: none), lane b of each
// warp working out block b's (cluster_planes::own_first_plane_of_lane); the same on every thread.
__device__ __forceinline__ int own_first_plane(uint32_t computed, int blocks, int planes_per_block,
                                               int rank, int lane) {
  const uint32_t own = cluster_planes::own_computed(computed, lane, blocks, planes_per_block);
  const uint32_t taken = __reduce_or_sync(0xFFFFFFFFu, own & (0u - own));
  const uint32_t without = __ballot_sync(0xFFFFFFFFu, lane < blocks && own == 0);
  const int mine =
      cluster_planes::own_first_plane_of_lane(computed, own, taken, without, lane, blocks);
  return __shfl_sync(0xFFFFFFFFu, mine, rank);
}

// n bytes from device memory into shared memory: all in flight at once as 16-byte loads where
// both ends are 16-byte aligned, else byte by byte. The caller synchronises.
__device__ __forceinline__ void stage_bytes(uint8_t* dst, const uint8_t* src, int n) {
  if (reinterpret_cast<uintptr_t>(src) % 16 == 0 && reinterpret_cast<uintptr_t>(dst) % 16 == 0 &&
      n % 16 == 0) {
    const uint4* from = reinterpret_cast<const uint4*>(src);
#pragma unroll 4
    for (int i = threadIdx.x; i < n / 16; i += kThreads)
      reinterpret_cast<uint4*>(dst)[i] = __ldg(from + i);
  } else {
    for (int i = threadIdx.x; i < n; i += kThreads) dst[i] = __ldg(src + i);
  }
}

// Pass 1 (along x) of one row, by a warp: lane `lane` writes the entries of x = 32 c + lane
// (c < kWords, x < nx) into `row`. occ_bits / free_bits: the row's occupied and free voxels as
// kWords 32-bit words, bit x % 32 of word x / 32, clear past nx; the same on every lane. For each
// word and class, the nearest voxel of that class in the words before and after it is the same
// for the whole warp, so a lane finds its nearest other-class voxel from its own word and one
// table entry a side, not by scanning every word.
template <int kWords>
__device__ __forceinline__ void pass1_row(const uint32_t (&occ_bits)[kWords],
                                          const uint32_t (&free_bits)[kWords], uint16_t* row,
                                          int nx, int lane, int32_t no_seed, bool pair_encoding) {
  uint32_t any_occ = 0, any_free = 0;
#pragma unroll
  for (int w = 0; w < kWords; ++w) any_occ |= occ_bits[w], any_free |= free_bits[w];
  if (any_occ == 0 || any_free == 0) {  // one class only (a quarter of a forest's rows): no seed
    const uint16_t e = entry(no_seed, any_occ != 0, pair_encoding);
#pragma unroll
    for (int c = 0; c < kWords; ++c)
      if (c * 32 + lane < nx) row[c * 32 + lane] = e;
    return;
  }
  // [w]: the nearest occupied / free position before word w and after it (-1: none)
  int occ_before[kWords], free_before[kWords];
  int occ_after[kWords], free_after[kWords];
  int ob = -1, fb = -1, oa = -1, fa = -1;
#pragma unroll
  for (int w = 0; w < kWords; ++w) {
    occ_before[w] = ob;
    free_before[w] = fb;
    if (occ_bits[w]) ob = w * 32 + 31 - __clz(occ_bits[w]);
    if (free_bits[w]) fb = w * 32 + 31 - __clz(free_bits[w]);
  }
#pragma unroll
  for (int w = kWords - 1; w >= 0; --w) {
    occ_after[w] = oa;
    free_after[w] = fa;
    if (occ_bits[w]) oa = w * 32 + __ffs(occ_bits[w]) - 1;
    if (free_bits[w]) fa = w * 32 + __ffs(free_bits[w]) - 1;
  }
#pragma unroll
  for (int c = 0; c < kWords; ++c) {
    const int x = c * 32 + lane;
    if (x >= nx) continue;
    const bool mine = (occ_bits[c] >> lane) & 1u;
    const uint32_t other = mine ? free_bits[c] : occ_bits[c];
    const uint32_t below = other & ((1u << lane) - 1u);
    const uint32_t above = other & ~((2u << lane) - 1u);  // 2u << 31 is 0: nothing above
    const int left = below ? c * 32 + 31 - __clz(below) : (mine ? free_before[c] : occ_before[c]);
    const int right = above ? c * 32 + __ffs(above) - 1 : (mine ? free_after[c] : occ_after[c]);
    int32_t d2 = no_seed;
    if (left >= 0) d2 = (x - left) * (x - left);
    if (right >= 0 && (right - x) * (right - x) < d2) d2 = (right - x) * (right - x);
    row[x] = entry(d2, mine, pair_encoding);
  }
}

// A warp per row, the row's occupancy as a 128-bit mask from coalesced loads; each lane scans
// every word of the mask for its nearest other-class voxel on each side (the first form; the
// table form below is the default's).
__device__ void pass1_rows_by_scan(const uint8_t* occ, uint16_t* line1, GridShape s, int planes,
                                   uint32_t repeats, int warp, int lane, int32_t no_seed,
                                   bool pair_encoding) {
  for (ComputedUnits at(repeats, warp, s.ny, 1); at.plane < planes;
       at.advance(repeats, kThreads / 32, s.ny, 1)) {
    const int row = at.plane * s.ny + at.a;
    const uint8_t* r = occ + int64_t(row) * s.nx;
    uint32_t bits[kMaxRowWords];
    bool mine[kMaxRowWords];
#pragma unroll
    for (int c = 0; c < kMaxRowWords; ++c) {
      const int x = c * 32 + lane;
      mine[c] = x < s.nx && r[x] != 0;
      bits[c] = __ballot_sync(0xFFFFFFFFu, mine[c]);
    }
#pragma unroll
    for (int c = 0; c < kMaxRowWords; ++c) {
      const int x = c * 32 + lane;
      if (x >= s.nx) continue;
      int left = -1, right = -1;
#pragma unroll
      for (int w = 0; w < kMaxRowWords; ++w) {
        const uint32_t other = (mine[c] ? ~bits[w] : bits[w]) & bits_below(s.nx - w * 32);
        const uint32_t below = other & bits_below(x - w * 32);
        if (below) left = w * 32 + 31 - __clz(below);
      }
#pragma unroll
      for (int w = kMaxRowWords - 1; w >= 0; --w) {
        const uint32_t other = (mine[c] ? ~bits[w] : bits[w]) & bits_below(s.nx - w * 32);
        const uint32_t above = other & bits_above(x - w * 32);
        if (above) right = w * 32 + __ffs(above) - 1;
      }
      int32_t d2 = no_seed;
      if (left >= 0) d2 = (x - left) * (x - left);
      if (right >= 0 && (right - x) * (right - x) < d2) d2 = (right - x) * (right - x);
      line1[row * s.nx + x] = entry(d2, mine[c], pair_encoding);
    }
  }
}

// A warp per row, the row's occupancy as a 128-bit mask (ballots over the staged bytes). For each
// word and class, the nearest voxel of that class in the words before and after it is the same for
// the whole warp, so a lane finds its nearest other-class voxel from its own word and one table
// entry a side, not by scanning every word.
// kWords: the row's 32-bit words the loops walk, kMaxRowWords or (ClusterVariant::
// pass1_fitted_words) the fewest that hold nx; the words past nx are empty either way.
template <int kWords = kMaxRowWords>
__device__ void pass1_rows_by_tables(const uint8_t* occ, uint16_t* line1, GridShape s, int planes,
                                     uint32_t repeats, int warp, int lane, int32_t no_seed,
                                     bool pair_encoding) {
  for (ComputedUnits at(repeats, warp, s.ny, 1); at.plane < planes;
       at.advance(repeats, kThreads / 32, s.ny, 1)) {
    const int row = at.plane * s.ny + at.a;
    const uint8_t* r = occ + int64_t(row) * s.nx;
    uint32_t occ_bits[kWords], free_bits[kWords];
#pragma unroll
    for (int w = 0; w < kWords; ++w) {
      const int x = w * 32 + lane;
      const bool inside = x < s.nx;
      const bool o = inside && r[x] != 0;
      occ_bits[w] = __ballot_sync(0xFFFFFFFFu, o);
      free_bits[w] = __ballot_sync(0xFFFFFFFFu, inside && !o);
    }
    pass1_row<kWords>(occ_bits, free_bits, line1 + row * s.nx, s.nx, lane, no_seed, pair_encoding);
  }
}

// The value voxel entry `e` contributes to the field of class `cls`: other-class voxels are seeds.
__device__ __forceinline__ int32_t field_value(uint16_t e, uint16_t cls) {
  return (e & kOccupiedBit) == cls ? int32_t(e & kMaxNoSeed) : 0;
}

// min(best, min_p field(p) + (u - p)^2) over a line of n entries `stride` apart, searched outward
// from u and stopped once k^2 alone reaches the best value. Probes past an end are clamped to
// it rather than tested: the end entry then counts at a larger distance than its own, which it
// was already counted at, so the minimum is unchanged and the loop has no per-side branches.
__device__ __forceinline__ int32_t line_search(const uint16_t* line, int stride, int u, int n,
                                               uint16_t cls, int32_t best) {
  const int reach = max(u, n - 1 - u);
  for (int k = 1; k <= reach && k * k < best; ++k) {
    const int k2 = k * k;
    best = min(best, field_value(line[max(u - k, 0) * stride], cls) + k2);
    best = min(best, field_value(line[min(u + k, n - 1) * stride], cls) + k2);
  }
  return best;
}

// The (z, y, x) of a flat index into a box of rows of nx and planes of ny rows, advanced by a
// fixed step with carries instead of a division per element.
struct BoxWalk {
  int x, y, z;
  int sx, sy, sz, nx, ny;
  __device__ BoxWalk(int v, int step, int nx_, int ny_) : nx(nx_), ny(ny_) {
    z = v / (nx * ny);
    y = (v - z * nx * ny) / nx;
    x = v - (z * ny + y) * nx;
    sz = step / (nx * ny);
    sy = (step - sz * nx * ny) / nx;
    sx = step - (sz * ny + sy) * nx;
  }
  __device__ void advance() {
    x += sx;
    y += sy;
    z += sz;
    if (x >= nx) x -= nx, ++y;
    if (y >= ny) y -= ny, ++z;
  }
};

// The block's planes as a pass before the last leaves them, to device memory (bench_esdf's
// per-pass timings, ClusterVariant::last_pass): the same stores as the full kernel's, so that
// the difference between two prefixes is the work of the passes between them.
__device__ void store_planes(const uint16_t* entries, float* out, int n, bool pair_encoding,
                             const SignedMetres& to_m) {
  for (int v = threadIdx.x; v < n; v += kThreads) {
    const uint16_t e = entries[v];
    const int32_t value = pair_encoding ? EdtPair16::value(e) : int32_t(e & kMaxNoSeed);
    out[v] = to_m(value, (e & kOccupiedBit) != 0);
  }
}

// Pass 2 with 2 kWords x-neighbours a thread as int16 halves (kernels/esdf/edt_pair_search.h: a
// probe is one load, one XOR and one DPX add-max per word), a warp per tile of kTileWords packs x
// (32 / kTileWords) rows. Pairs take 8 x 4 and quads 4 x 8: at nx = 80 each tile row is 32 B and
// four rows lie in distinct banks, so a half-warp's 8-byte loads do not conflict. The host admits
// nx a multiple of the pack only, so that every pack is one aligned load.
// pair_out: plane2 in EdtPair16's encoding (for pass 3 on packs, which then reads it as it is),
// else class bit | value.
template <int kWords, int kTileWords>
__device__ void pass2_packed(const uint16_t* line1, uint16_t* plane2, GridShape s, int planes,
                             uint32_t repeats, int warp, int lane, bool pair_out) {
  constexpr int kTileRows = 32 / kTileWords;
  const int packs = s.nx / (2 * kWords), plane = s.nx * s.ny;
  const int tiles_x = (packs + kTileWords - 1) / kTileWords;
  const int tiles_y = (s.ny + kTileRows - 1) / kTileRows;
  for (ComputedUnits at(repeats, warp, tiles_x, tiles_y); at.plane < planes;
       at.advance(repeats, kThreads / 32, tiles_x, tiles_y)) {
    const int pz = at.plane;
    const int px = at.a * kTileWords + (lane % kTileWords);
    const int y = at.b * kTileRows + lane / kTileWords;
    if (px >= packs || y >= s.ny) continue;
    using Pack = PackedWords<kWords>;
    const Pack* column = reinterpret_cast<const Pack*>(line1 + pz * plane) + px;
    const Pack own = column[y * packs];
    const Pack best =
        packed_line_search<kWords>([&](int q) { return column[q]; }, own, y, s.ny, packs);
    Pack put;
#pragma unroll
    for (int i = 0; i < kWords; ++i)  // an occupied half's value inverted, or its class bit set
      put.w[i] = pair_out ? best.w[i] ^ EdtPair16::class_mask(own.w[i])
                          : best.w[i] | (own.w[i] & 0x80008000u);
    reinterpret_cast<Pack*>(plane2 + pz * plane)[y * packs + px] = put;
  }
}

// What pass 3 on packs reads and writes in a block: its gathered z-columns ([z][column_share],
// in EdtPair16's encoding), the space for their floors (plane2's, once the cluster has copied it),
// and the field's positions [c0, c0 + nc) of every plane.
struct Pass3Block {
  const uint16_t* columns;
  uint32_t* floors;
  float* out;  // the world's field
  int nz, column_share, nc, plane, c0;
  bool floored;        // ClusterVariant::column_floors
  bool vector_stores;  // the field is aligned for one store of a pack's floats
};

// Pass 3 along z on 2 kWords neighbouring columns a thread as int16 halves (pairs, or quads with
// ClusterVariant::pass3_width 4; the host admits nx a multiple of them, so nc and every share
// hold whole packs). With the floors, each pack of columns first gets the minimum of its field per
// class, [pack] as free voxels read it and [packs + pack] as occupied ones do: a z-column whose
// field barely varies (a forest's, an empty world's) then ends its searches at the first step
// instead of walking it. kFast: to_m3 holds a table and the stores are vectors (the default's
// case, without the tests in the loop); a pack whose squared distances all lie inside the table
// then reads its metres with no branch, the occupied halves' signs flipped (negation is exact).
template <int kWords, bool kFast>
__device__ void pass3_packed(const Pass3Block& b, const SignedMetres& to_m3) {
  using Pack = PackedWords<kWords>;
  constexpr int kVoxels = 2 * kWords;
  const int share_packs = b.column_share / kVoxels, nc_packs = b.nc / kVoxels;
  const Pack* entries = reinterpret_cast<const Pack*>(b.columns);
  Pack* floors = reinterpret_cast<Pack*>(b.floors);
  if (b.floored)
    for (int j = threadIdx.x; j < nc_packs; j += kThreads) {
      const PackedFloors<kWords> f =
          packed_line_floors<kWords>([&](int q) { return entries[q + j]; }, b.nz, share_packs);
      floors[j] = f.free;
      floors[share_packs + j] = f.occupied;
    }
  __syncthreads();
  // pack x of plane z for v = z * nc_packs + x, v stepped by kThreads with one carry; the entry's
  // index and the output's offset in the world (below 2^31 floats: the layout's grids are far
  // smaller) stepped with them, not multiplied out per pack
  const int packs = max(nc_packs, 1);
  const int sz = kThreads / packs, sx = kThreads - sz * packs;
  int x = int(threadIdx.x) % packs, z = int(threadIdx.x) / packs;
  int w = z * share_packs + x;
  int o = z * b.plane + b.c0 + kVoxels * x;  // a multiple of the pack: so are nx and c0
  const int w_step = sz * share_packs + sx, w_carry = share_packs - packs;
  const int o_step = sz * b.plane + kVoxels * sx, o_carry = b.plane - kVoxels * packs;
  while (nc_packs > 0 && z < b.nz) {
    const auto line = [&](int q) { return entries[q + x]; };
    const Pack own = entries[w];
    const Pack best = b.floored ? packed_line_search<kWords>(
                                      line, own, z, b.nz, share_packs,
                                      PackedFloors<kWords>{floors[x], floors[share_packs + x]})
                                : packed_line_search<kWords>(line, own, z, b.nz, share_packs);
    float m[kVoxels];
    pack_metres<kWords, kFast>(best, own, to_m3, m);
    float* dst = b.out + o;
    if (kFast || b.vector_stores) {
      if constexpr (kWords == 2)
        *reinterpret_cast<float4*>(dst) = make_float4(m[0], m[1], m[2], m[3]);
      else
        *reinterpret_cast<float2*>(dst) = make_float2(m[0], m[1]);
    } else {
#pragma unroll
      for (int i = 0; i < kVoxels; ++i) dst[i] = m[i];
    }
    x += sx, z += sz, w += w_step, o += o_step;
    if (x >= packs) x -= packs, ++z, w += w_carry, o += o_carry;
  }
}

// Where pass 3's gather reads a plane: a block of the cluster and a plane of its plane2.
struct PlaneSource {
  int rank, plane;
};

// Pass 3's gather when nz <= 32: 16-byte units [0, units) of every plane z's share into
// columns[z][column_share], the share of plane z at the shared::cluster address lane z holds in
// share_of_lane. kBatch units a thread are loaded before any is stored, so that their DSMEM
// latencies overlap (one at a time, the stores waited for each load); (z, unit) steps by carries.
template <int kBatch>
__device__ void gather_shares(uint16_t* columns, uint32_t share_of_lane, int nz, int units,
                              int column_share) {
  if (units == 0) return;  // the same on every thread
  const int sz = kThreads / units, sj = kThreads - sz * units;
  int z = int(threadIdx.x) / units, j = int(threadIdx.x) - z * units;
  for (int first = 0; first < nz * units; first += kBatch * kThreads) {  // the same trip count
    uint4 v[kBatch];                                                     // on every thread
    int at[kBatch];  // the unit's index in columns as uint4, or -1 past the end
#pragma unroll
    for (int k = 0; k < kBatch; ++k) {
      const uint32_t share = __shfl_sync(0xFFFFFFFFu, share_of_lane, min(z, nz - 1));
      at[k] = z < nz ? z * (column_share / 8) + j : -1;
      if (z < nz) v[k] = load_cluster_16(share + 16u * uint32_t(j));
      z += sz, j += sj;
      if (j >= units) j -= units, ++z;
    }
#pragma unroll
    for (int k = 0; k < kBatch; ++k)
      if (at[k] >= 0) reinterpret_cast<uint4*>(columns)[at[k]] = v[k];
  }
}

// The push form of pass 3's gather (ClusterVariant::push_columns), from the block that computed
// a plane: its 16-byte units, each loaded once, stored asynchronously into the columns of every
// plane z in [z_first, z_end) (the planes that repeat it) of the block whose share holds the
// unit, each store counted by that block's mbarrier. No block waits for the cluster, and none
// loads from another: a block waits only for the bytes of its own share.
__device__ void push_columns(const uint16_t* plane2, const uint16_t* columns, const void* barrier,
                             int z_first, int z_end, int plane, int column_share) {
  const int share_units = column_share / 8, units = plane / 8;
  const int sr = kThreads / share_units, sj = kThreads - sr * share_units;
  int r = int(threadIdx.x) / share_units, j = int(threadIdx.x) - r * share_units;
  const uint32_t z_step = uint32_t(column_share) * 2u;  // bytes from a plane's share to the next
  for (int u = threadIdx.x; u < units; u += kThreads) {
    const uint4 v = reinterpret_cast<const uint4*>(plane2)[u];
    const uint32_t to_barrier = cluster_shared_address(barrier, r);
    uint32_t to =
        cluster_shared_address(columns, r) + 16u * uint32_t(j) + uint32_t(z_first) * z_step;
    for (int z = z_first; z < z_end; ++z, to += z_step) store_cluster_16_async(to, v, to_barrier);
    r += sr, j += sj;
    if (j >= share_units) j -= share_units, ++r;
  }
}

// push_columns by the bulk-copy engine (ClusterVariant::bulk_pushes): a copy for each other
// block and plane, the share of `plane2`'s plane (contiguous there) into that block's column row
// z (contiguous too), counted on the receiver's mbarrier. At most (blocks - 1) x nz copies (168
// at 8 x 24), one a thread, where the st.async form stored 16 bytes at a time (21 stores a thread
// where a plane stands for 10). A bulk copy goes to another block only (compute-sanitizer
// refuses one to the block itself), so the block's own share still goes by st.async. The caller
// fenced and synchronised the block since writing plane2.
__device__ void push_columns_bulk(const uint16_t* plane2, const uint16_t* columns,
                                  const void* barrier, int z_first, int z_end, int plane,
                                  int column_share, int blocks, int rank) {
  const int others = blocks - 1, copies = others * (z_end - z_first);
  for (int t = threadIdx.x; t < copies; t += kThreads) {
    const int z = z_first + t / others, k = t - (t / others) * others;
    const int r = k < rank ? k : k + 1;
    const int c0 = r * column_share, nc = min(column_share, plane - c0);
    if (nc <= 0) continue;
    copy_cluster_bulk(cluster_shared_address(columns + z * column_share, r), plane2 + c0,
                      uint32_t(nc) * 2u, cluster_shared_address(barrier, r));
  }
  const int c0 = rank * column_share, units = max(0, min(column_share, plane - c0)) / 8;
  if (units == 0) return;
  const uint32_t to_barrier = cluster_shared_address(barrier, rank);
  const uint32_t to_columns = cluster_shared_address(columns, rank);
  const uint4* from = reinterpret_cast<const uint4*>(plane2 + c0);
  for (int t = threadIdx.x; t < units * (z_end - z_first); t += kThreads) {
    const int dz = t / units, u = t - dz * units;
    store_cluster_16_async(
        to_columns + (uint32_t(z_first + dz) * uint32_t(column_share) + 8u * uint32_t(u)) * 2u,
        from[u], to_barrier);
  }
}

// kZ (envs/esdf.h): kLocalColumns and kLocalEnvelope copy, after pass 2, whole z-columns of the
// block's share of the plane from the cluster (16-byte DSMEM loads) and run pass 3 on local shared
// memory: an outward search per voxel, or Meijster's envelope per column (a thread a column, its
// stack in the block's own plane2 once the cluster has copied it, f cached in the stack so the
// results overwrite the column in place). kRemoteVoxels searches the other blocks' planes voxel
// by voxel (the first form, kept for the A/B in bench_esdf). kMinBlocks: the blocks an SM the
// registers must admit (ClusterVariant::blocks_per_sm; 0: no bound, ptxas picks 46 to 49).
// kClock (kLocalPairs only): thread 0 of each block records the global timer at the phase ends of
// detail::ClusterPhase into form.phase_clocks, after a block barrier at each (timing only: the
// barriers the other instantiations lack make it a little slower), its registers held to 3
// blocks an SM as the default's are (left alone, ptxas took 79 and 2 blocks an SM).
template <ClusterZPass kZ, int kMinBlocks = 0, bool kClock = false, bool kListed = false>
__global__ void __launch_bounds__(kThreads, kClock ? 3 : kMinBlocks)
    cluster_signed_edt_kernel(const uint8_t* __restrict__ occupancy, float* __restrict__ esdf,
                              GridShape s, ClusterLayout layout, detail::ClusterVariant form,
                              float resolution_m, float cap_m,
                              const int32_t* __restrict__ env_list) {
  extern __shared__ __align__(16) uint16_t smem[];
  const auto mark = [&](detail::ClusterPhase phase) {
    if constexpr (kClock) {
      __syncthreads();
      if (threadIdx.x == 0) {  // the GPU's nanosecond timer: one clock for the cluster's SMs
        long long t;
        asm volatile("mov.u64 %0, %%globaltimer;" : "=l"(t));
        form.phase_clocks[int64_t(blockIdx.x) * detail::kClusterPhaseSlots + int(phase)] = t;
      }
    }
  };
  mark(detail::ClusterPhase::kStart);
  const int planes_per_block = layout.planes_per_block, column_share = layout.column_share;
  const int line1_elems = int(layout.line1_elems);
  const bool stage_occupancy = form.stage_occupancy, row_tables = form.pass1_tables;
  const bool y_tiles = form.pass2_tiles;
  const int y_width = form.pass2_width, last_pass = form.last_pass;
  cg::cluster_group cluster = cg::this_cluster();
  const int rank = int(cluster.block_rank());
  // kListed: the world from env_list (a separate instantiation: read in every form, it took the
  // envelope form from 64 registers to 80)
  const int64_t env = kListed ? int64_t(env_list[blockIdx.x / cluster.num_blocks()])
                              : int64_t(blockIdx.x / cluster.num_blocks());
  const int plane = s.nx * s.ny;
  const int z0 = rank * planes_per_block;
  const int planes = max(0, min(planes_per_block, s.nz - z0));
  uint16_t* line1 = smem;
  uint16_t* plane2 = smem + line1_elems;
  const int32_t no_seed = s.no_seed_squared();
  const uint8_t* occ_world = occupancy + env * s.voxels();
  const uint8_t* occ = occ_world + int64_t(z0) * plane;
  const int lane = threadIdx.x & 31, warp = threadIdx.x >> 5;
  float* table = layout.table_elems ? reinterpret_cast<float*>(smem + layout.table_elems) : nullptr;
  if (table)  // read only after the barriers below
    for (int v = threadIdx.x; v < kDistanceTable; v += kThreads)
      table[v] = signed_distance_m(v, false, no_seed, resolution_m, cap_m);
  const SignedMetres to_m{table, no_seed, resolution_m, cap_m};

  // The block's occupancy planes, one byte a voxel, into plane2's space (pass 2 overwrites it):
  // all of it in flight at once as 16-byte loads, where pass 1 reading device memory row by row
  // would wait a DRAM latency per row and warp.
  uint32_t repeats = 0;  // repeated_planes: 0 where the occupancy is not staged
  // a block's first plane may repeat the block below's last (bit 0 of repeats), read from there
  // in pass 3's gather: not in the prefixes, which store the block's own planes
  const bool across = kZ != ClusterZPass::kRemoteVoxels && form.copy_across_blocks &&
                      form.copy_repeated_planes && last_pass == 3 && no_seed <= kPairMaxNoSeed &&
                      s.nz <= 32;
  // ClusterVariant::balance_planes: the world's computed planes (those that repeat no plane below
  // them) dealt to the cluster's blocks in turn, computed plane k to block k % blocks in its slot
  // k / blocks, so that no block computes more than one plane beyond any other; pass 3's gather
  // reads each plane from the block that computed it. Each block publishes its planes' repeat
  // bits in plane2's space past the staged bytes (free until pass 2 writes there).
  const bool balanced = across && stage_occupancy && form.balance_planes;
  constexpr int kRegisterPlanes = 3;  // repeats_in_registers: the block's planes it compares so
  const bool in_registers = balanced && form.repeats_in_registers &&
                            planes_per_block <= kRegisterPlanes && plane % 16 == 0 &&
                            reinterpret_cast<uintptr_t>(occ_world) % 16 == 0;
  // ClusterVariant::own_planes_first: the block's planes kept where they were staged
  const bool own_first = in_registers && form.own_planes_first && form.push_columns;
  // ClusterVariant::push_columns: decided once the deal is known (a computed plane a block)
  const bool push_capable = kZ == ClusterZPass::kLocalPairs && balanced && form.push_columns &&
                            layout.push_line1_elems > 0;
  uint64_t* push_barrier =
      reinterpret_cast<uint64_t*>(reinterpret_cast<uint8_t*>(plane2) + layout.push_barrier_bytes);
  // ClusterVariant::deal_by_stores: word r of deal_words from block r, counted by deal_barrier;
  // without it, word 0 is the block's own, which the cluster reads
  const int blocks = int(cluster.num_blocks());
  const bool by_stores = balanced && form.deal_by_stores && layout.deal_barrier_bytes > 0 &&
                         blocks <= edt_cluster::kMaxDealWords;
  uint32_t* deal_words = reinterpret_cast<uint32_t*>(reinterpret_cast<uint8_t*>(plane2) +
                                                     (planes_per_block * plane + 3) / 4 * 4);
  uint64_t* deal_barrier =
      reinterpret_cast<uint64_t*>(reinterpret_cast<uint8_t*>(plane2) + layout.deal_barrier_bytes);
  if (threadIdx.x == 0 && (by_stores || push_capable)) {
    if (by_stores) {  // expecting a word from every block
      cuda::ptx::mbarrier_init(deal_barrier, 1);
      cuda::ptx::mbarrier_arrive_expect_tx(cuda::ptx::sem_release, cuda::ptx::scope_cta,
                                           cuda::ptx::space_shared, deal_barrier,
                                           uint32_t(blocks) * 4u);
    }
    if (push_capable) {  // expecting the bytes of the block's share
      cuda::ptx::mbarrier_init(push_barrier, 1);
      const int nc = max(0, min(column_share, plane - rank * column_share));
      cuda::ptx::mbarrier_arrive_expect_tx(cuda::ptx::sem_release, cuda::ptx::scope_cta,
                                           cuda::ptx::space_shared, push_barrier,
                                           uint32_t(s.nz) * uint32_t(nc) * 2u);
    }
    cuda::ptx::fence_mbarrier_init(cuda::ptx::sem_release, cuda::ptx::scope_cluster);
  }
  // the mbarriers initialised before any block stores to them: this arrive's wait comes after
  // the comparison, whose loads hide it
  if (by_stores) cuda::ptx::barrier_cluster_arrive(cuda::ptx::sem_relaxed);
  if (in_registers) {  // line1's space is free until after the deal's barrier
    repeats = repeats_in_registers<kRegisterPlanes>(occ_world, z0, planes, plane,
                                                    reinterpret_cast<uint8_t*>(plane2), own_first,
                                                    reinterpret_cast<uint32_t*>(line1));
  } else if (stage_occupancy) {
    uint8_t* staged = reinterpret_cast<uint8_t*>(plane2);
    stage_bytes(staged, occ, planes * plane);
    occ = staged;
    __syncthreads();
    if (form.copy_repeated_planes && planes <= 32) repeats = repeated_planes(staged, planes, plane);
    // the first plane against the block below's last, in device memory (that block staged it)
    if (across && rank > 0 && planes > 0 &&
        block_bytes_equal<true>(staged, occ_world + (z0 - 1) * int64_t(plane), plane))
      repeats |= 1u;
  }
  mark(detail::ClusterPhase::kStaged);

  BalancedPlanes deal(0u, int(cluster.num_blocks()));  // balanced: the world's computed planes
  int first_plane = -1;  // balanced: the lowest plane the block computes (-1: none)
  int work_planes = planes;
  bool push = false;
  uint16_t* pass1_out = line1;  // pass 1's planes, pass 2's input
  if (balanced) {
    const uint32_t mine = planes > 0 ? repeats << z0 : 0u;
    uint32_t word;  // lane b: block b's (blocks <= 16 lanes)
    if (by_stores) {
      cuda::ptx::barrier_cluster_wait();  // every block's mbarriers initialised
      if (int(threadIdx.x) < blocks)
        store_cluster_4_async(cluster_shared_address(deal_words + rank, int(threadIdx.x)), mine,
                              cluster_shared_address(deal_barrier, int(threadIdx.x)));
      wait_bounded(deal_barrier);
      word = lane < blocks ? deal_words[lane] : 0u;
    } else {
      if (threadIdx.x == 0) *deal_words = mine;
      cluster.sync();  // every block's bits published, its staged planes compared (its mbarrier)
      word = lane < blocks ? *cluster.map_shared_rank(deal_words, lane) : 0u;
    }
    // every warp ORs the cluster's words
    deal.computed = ~__reduce_or_sync(0xFFFFFFFFu, word) & bits_below(s.nz);
    // read the others' words: they may overwrite theirs after the wait
    if (!by_stores) cluster.barrier_arrive();
    // the same on every block of the cluster: a computed plane a block at most
    push = push_capable && popc32(deal.computed) <= deal.blocks;
    if (push)
      pass1_out = plane2 + layout.push_line1_elems;
    else if (push_capable && threadIdx.x == 0)  // its space is pass 2's: no st.async will come
      invalidate_mbarrier(push_barrier);
    uint8_t* staged = reinterpret_cast<uint8_t*>(plane2);
    if (push && own_first) {
      first_plane = own_first_plane(deal.computed, deal.blocks, planes_per_block, rank, lane);
      work_planes = first_plane >= 0 ? 1 : 0;
      if (first_plane >= z0 && first_plane < z0 + planes) {
        occ = staged + (first_plane - z0) * plane;  // staged by repeats_in_registers
      } else {
        occ = staged;
        if (first_plane >= 0) stage_bytes(staged, occ_world + int64_t(first_plane) * plane, plane);
      }
    } else {
      work_planes = deal.count(rank);
      first_plane = work_planes > 0 ? deal.plane(rank, 0) : -1;
      occ = staged;
      for (int j = 0; j < work_planes; ++j)
        stage_bytes(staged + j * plane, occ_world + int64_t(deal.plane(rank, j)) * plane, plane);
    }
    repeats = 0;
    __syncthreads();
    if (by_stores && threadIdx.x == 0) invalidate_mbarrier(deal_barrier);  // pass 2 may write there
  }

  mark(detail::ClusterPhase::kDealt);
  if constexpr (kClock)
    if (threadIdx.x == 0)
      form.phase_clocks[int64_t(blockIdx.x) * detail::kClusterPhaseSlots +
                        detail::kClusterPhaseSlots - 1] = work_planes + (push ? 256 : 0);

  // pass 1, along x: a warp per row
  if (row_tables && form.pass1_fitted_words && s.nx <= 32)
    pass1_rows_by_tables<1>(occ, pass1_out, s, work_planes, repeats, warp, lane, no_seed,
                            y_width > 1);
  else if (row_tables && form.pass1_fitted_words && s.nx <= 64)
    pass1_rows_by_tables<2>(occ, pass1_out, s, work_planes, repeats, warp, lane, no_seed,
                            y_width > 1);
  else if (row_tables && form.pass1_fitted_words && s.nx <= 96)
    pass1_rows_by_tables<3>(occ, pass1_out, s, work_planes, repeats, warp, lane, no_seed,
                            y_width > 1);
  else if (row_tables)
    pass1_rows_by_tables(occ, pass1_out, s, work_planes, repeats, warp, lane, no_seed, y_width > 1);
  else
    pass1_rows_by_scan(occ, pass1_out, s, work_planes, repeats, warp, lane, no_seed, y_width > 1);
  __syncthreads();
  if (balanced && !by_stores) cluster.barrier_wait();  // every block has read this block's word
  mark(detail::ClusterPhase::kPass1);
  float* out = esdf + env * s.voxels();
  if (last_pass == 1) {  // timing only: the field as pass 1 left it
    copy_repeated_planes(pass1_out, planes, plane, repeats);
    __syncthreads();
    store_planes(pass1_out, out + int64_t(z0) * plane, planes * plane, y_width > 1, to_m);
    return;
  }

  // pass 2, along y: each voxel searches its y-line outward from itself. plane2 is written in
  // EdtPair16's encoding where pass 3 runs on packs, so that neither its gather nor its searches
  // convert entries; class bit | value otherwise
  const bool pair_planes = kZ == ClusterZPass::kLocalPairs;
  if (y_width == 2) {
    pass2_packed<1, kPairTileX>(pass1_out, plane2, s, work_planes, repeats, warp, lane,
                                pair_planes);
  } else if (y_width == 4) {
    pass2_packed<2, kQuadTileX>(pass1_out, plane2, s, work_planes, repeats, warp, lane,
                                pair_planes);
  } else if (y_tiles) {
    // a warp per 8 x 4 tile of a plane: 32 neighbours end their searches at similar steps, so
    // lanes wait less for the warp's longest (on forest worlds 4.06 steps a warp on average
    // against 5.56 for 32 voxels of a row, and 2.06 a voxel); at nx = 80 a tile's four rows of
    // 16 B lie in distinct banks
    const int tiles_x = (s.nx + kTileX - 1) / kTileX, tiles_y = (s.ny + kTileY - 1) / kTileY;
    const int plane_tiles = tiles_x * tiles_y;
    for (int t = warp; t < work_planes * plane_tiles; t += kThreads / 32) {
      const int pz = t / plane_tiles, ty = (t - pz * plane_tiles) / tiles_x;
      if (repeated(repeats, pz)) continue;
      const int x = (t - pz * plane_tiles - ty * tiles_x) * kTileX + (lane % kTileX);
      const int y = ty * kTileY + lane / kTileX;
      if (x >= s.nx || y >= s.ny) continue;
      const uint16_t* column = pass1_out + pz * plane + x;
      const uint16_t own = column[y * s.nx];
      const uint16_t cls = own & kOccupiedBit;
      plane2[pz * plane + y * s.nx + x] =
          entry(line_search(column, s.nx, y, s.ny, cls, own & kMaxNoSeed), cls != 0, pair_planes);
    }
  } else {
    BoxWalk at(threadIdx.x, kThreads, s.nx, s.ny);
    for (int v = threadIdx.x; v < work_planes * plane; v += kThreads, at.advance()) {
      if (repeated(repeats, at.z)) continue;
      const uint16_t* column = pass1_out + at.z * plane + at.x;
      const uint16_t own = column[at.y * s.nx];
      const uint16_t cls = own & kOccupiedBit;
      plane2[v] = entry(line_search(column, s.nx, at.y, s.ny, cls, own & kMaxNoSeed), cls != 0,
                        pair_planes);
    }
  }
  copy_repeated_planes(plane2, planes, plane, repeats);
  // planes 0 .. remote - 1 repeat the block below's last plane: markers, not values
  const int remote = repeats == ~0u ? 32 : __ffs(int(~repeats)) - 1;
  if (int(threadIdx.x) < remote) plane2[threadIdx.x * plane] = kRemotePlane;
  if (last_pass == 2) {  // timing only: no block reads another's planes, so none waits
    __syncthreads();
    store_planes(plane2, out + int64_t(z0) * plane, planes * plane, pair_planes, to_m);
    return;
  }
  mark(detail::ClusterPhase::kPass2);
  // where pass 3's table lies for floors at `floors` (nullptr: no table)
  const auto pass3_table_at = [&](uint16_t* floors) -> float* {
    return form.column_floors && form.pass3_table && layout.pass3_table_elems
               ? reinterpret_cast<float*>(floors + layout.pass3_table_elems)
               : nullptr;
  };
  if (push) {
    if (form.bulk_pushes) fence_proxy_async_shared();  // pass 2's stores, for the bulk copies
    __syncthreads();                                   // the block's plane is complete
    if (work_planes > 0) {  // its plane and those that repeat it, to every block's columns
      const uint32_t above = deal.computed & ~bits_below(first_plane + 1);
      const int z_end = above ? lowest_bit32(above) : s.nz;
      if (form.bulk_pushes)
        push_columns_bulk(plane2, line1, push_barrier, first_plane, z_end, plane, column_share,
                          blocks, rank);
      else
        push_columns(plane2, line1, push_barrier, first_plane, z_end, plane, column_share);
    }
    // matched by the wait at the end: no block exits while its stores may be in flight
    cuda::ptx::barrier_cluster_arrive(cuda::ptx::sem_relaxed);
    // pass 3's table in pass 1's space (pass 2 has read it) while the columns come
    if (float* z_table = pass3_table_at(plane2 + layout.push_line1_elems))
      for (int v = threadIdx.x; v < kDistanceTable; v += kThreads)
        z_table[v] = signed_distance_m(v, false, no_seed, resolution_m, cap_m);
    if (form.idle_sleep_ns > 0 && work_planes == 0)
      wait_sleeping(push_barrier, uint32_t(form.idle_sleep_ns));
    else
      wait_bounded(push_barrier);  // every byte of the block's share has arrived
  } else {
    cluster.sync();  // every block's plane2 is complete and visible to the cluster
  }

  if constexpr (kZ != ClusterZPass::kRemoteVoxels) {
    // gather whole z-columns of in-plane positions [c0, c0 + nc) from the cluster into line1,
    // laid out [z][column_share], then search them in local shared memory
    const int c0 = rank * column_share;
    const int nc = max(0, min(column_share, plane - c0));
    uint16_t* columns = line1;
    // bit z: plane z holds a kRemotePlane marker (plane 0 never does), read from the nearest
    // plane below it with values; every warp reads plane z's position 0 in lane z. Only where
    // `across` (nz <= 32): clear_at_or_below takes positions below 32, and a z past them must
    // read its own plane
    uint32_t remote_planes = 0;
    if (across && !balanced) {
      bool marked = false;
      if (lane < s.nz) {
        const int owner = lane / planes_per_block;
        marked = cluster.map_shared_rank(
                     plane2, owner)[(lane - owner * planes_per_block) * plane] == kRemotePlane;
      }
      remote_planes = __ballot_sync(0xFFFFFFFFu, marked);
    }
    // the block of the cluster and the plane of its plane2 that hold plane z's values
    const auto source_of = [&](int z) -> PlaneSource {
      if (balanced) {
        const int k = deal.ordinal(z);
        return {deal.owner(k), deal.slot(k)};
      }
      const int zv = across ? clear_at_or_below(remote_planes, z) : z;
      const int owner = zv / planes_per_block;
      return {owner, zv - owner * planes_per_block};
    };
    const auto source_plane = [&](int z) -> const uint16_t* {
      const PlaneSource at = source_of(z);
      return cluster.map_shared_rank(plane2, at.rank) + at.plane * plane;
    };
    if (push) {
      // the columns came with the pushes
    } else if (plane % 8 == 0 && s.nz <= 32) {
      // lane z holds the shared::cluster address of plane z's share, read by a shuffle
      uint32_t share_of_lane = 0;
      if (lane < s.nz) {
        const PlaneSource at = source_of(lane);
        share_of_lane = cluster_shared_address(plane2 + at.plane * plane + c0, at.rank);
      }
      gather_shares<4>(columns, share_of_lane, s.nz, nc / 8, column_share);
    } else if (plane % 8 == 0) {  // every share then starts on a 16-byte boundary in every plane
      const int units = nc / 8;
      for (int i = threadIdx.x; i < s.nz * units; i += kThreads) {
        const int z = i / units, j = i - z * units;
        const uint16_t* src = source_plane(z) + c0 + 8 * j;
        reinterpret_cast<uint4*>(columns + z * column_share)[j] =
            *reinterpret_cast<const uint4*>(src);
      }
    } else {
      for (int i = threadIdx.x; i < s.nz * nc; i += kThreads) {
        const int z = i / nc, j = i - z * nc;
        columns[z * column_share + j] = source_plane(z)[c0 + j];
      }
    }
    if constexpr (kZ == ClusterZPass::kLocalPairs) {
      mark(detail::ClusterPhase::kColumns);
      const bool floored = form.column_floors;
      // the floors (and pass 3's table after them) in plane2's space once the cluster has copied
      // it, or with the pushes in pass 1's space: no other block reads this one's
      uint16_t* floors = push ? plane2 + layout.push_line1_elems : plane2;
      if (push) {
        // the columns are here, and the floors' space is free
      } else if (floored) {
        cluster.sync();  // the cluster has copied this block's plane2: its space holds the floors
      } else {
        cluster.barrier_arrive();  // done reading the other blocks; they wait for this at exit
        __syncthreads();           // the block's columns are gathered
      }
      // the metres of small squared distances, after the floors (ClusterVariant::pass3_table)
      float* z_table = pass3_table_at(floors);
      if (z_table && !push)  // the push form made it while its columns came
        for (int v = threadIdx.x; v < kDistanceTable; v += kThreads)
          z_table[v] = signed_distance_m(v, false, no_seed, resolution_m, cap_m);
      const SignedMetres to_m3{z_table ? z_table : table, no_seed, resolution_m, cap_m};
      const Pass3Block b{columns,      reinterpret_cast<uint32_t*>(floors),
                         out,          s.nz,
                         column_share, nc,
                         plane,        c0,
                         floored,      layout.pair_stores};
      const bool fast = to_m3.table != nullptr && b.vector_stores;
      if (form.pass3_width == 4)
        fast ? pass3_packed<2, true>(b, to_m3) : pass3_packed<2, false>(b, to_m3);
      else
        fast ? pass3_packed<1, true>(b, to_m3) : pass3_packed<1, false>(b, to_m3);
      mark(detail::ClusterPhase::kPass3);
      if (push || !floored)  // this block's plane2 alive until the cluster copied it (pull), its
        cluster.barrier_wait();  // stores complete (push)
      mark(detail::ClusterPhase::kEnd);
    } else if constexpr (kZ == ClusterZPass::kLocalColumns) {
      cluster.barrier_arrive();  // done reading the other blocks; they wait for this before exit
      __syncthreads();
      BoxWalk at(threadIdx.x, kThreads, max(nc, 1), 1);
      for (int v = threadIdx.x; v < s.nz * nc; v += kThreads, at.advance()) {
        const uint16_t* column = columns + at.x;
        const uint16_t own = column[at.z * column_share];
        const uint16_t cls = own & kOccupiedBit;
        const int32_t best = line_search(column, column_share, at.z, s.nz, cls, own & kMaxNoSeed);
        out[int64_t(at.z) * plane + c0 + at.x] = to_m(best, cls != 0);
      }
      cluster.barrier_wait();  // keep this block's plane2 alive until the cluster has copied it
    } else {
      cluster.sync();  // the cluster has copied this block's plane2: its space holds the stacks
      uint32_t* stack = reinterpret_cast<uint32_t*>(plane2) + threadIdx.x;
      for (int c = threadIdx.x; c < nc; c += kThreads) {
        uint16_t* col = columns + c;
        edt_envelope_pass_by_runs<EnvelopeEntry8>(
            s.nz, no_seed, [&](int32_t p) { return (col[p * column_share] & kOccupiedBit) != 0; },
            [&](int32_t p) { return int32_t(col[p * column_share] & kMaxNoSeed); }, stack, kThreads,
            [&](int32_t u, bool occupied, int32_t v) {
              col[u * column_share] = uint16_t((occupied ? kOccupiedBit : 0) | v);
            });
      }
      __syncthreads();
      BoxWalk at(threadIdx.x, kThreads, max(nc, 1), 1);
      for (int v = threadIdx.x; v < s.nz * nc; v += kThreads, at.advance()) {
        const uint16_t e = columns[at.z * column_share + at.x];
        out[int64_t(at.z) * plane + c0 + at.x] = to_m(e & kMaxNoSeed, (e & kOccupiedBit) != 0);
      }
    }
  } else {
    // pass 3, along z: each voxel searches its z-line across the cluster's planes
    for (int v = threadIdx.x; v < planes * plane; v += kThreads) {
      const int pz = v / plane, in_plane = v - pz * plane;
      const int z = z0 + pz;
      const uint16_t own = plane2[v];
      const uint16_t cls = own & kOccupiedBit;
      int32_t best = own & kMaxNoSeed;
      for (int k = 1; k * k < best; ++k) {
        const bool lo = z - k >= 0, hi = z + k < s.nz;
        if (!lo && !hi) break;
        if (lo) {
          const int zz = z - k, owner = zz / planes_per_block;
          const uint16_t* remote = cluster.map_shared_rank(plane2, owner);
          best = min(
              best,
              field_value(remote[(zz - owner * planes_per_block) * plane + in_plane], cls) + k * k);
        }
        if (hi) {
          const int zz = z + k, owner = zz / planes_per_block;
          const uint16_t* remote = cluster.map_shared_rank(plane2, owner);
          best = min(
              best,
              field_value(remote[(zz - owner * planes_per_block) * plane + in_plane], cls) + k * k);
        }
      }
      out[int64_t(z) * plane + in_plane] = to_m(best, cls != 0);
    }
    cluster.sync();  // keep this block's shared memory alive until the cluster has read it
  }
}

size_t smem_limit() { return size_t(device_info().max_shared_per_block_optin); }

}  // namespace

bool fused_cluster_edt_supported(GridShape s) {
  if (!device_info().present || device_info().compute_major < 9) return false;  // clusters: sm_90+
  return cluster_layout(s, smem_limit(), kPortableCluster, 0, false).cluster > 0;
}

namespace detail {

bool cluster_packing_accepts(GridShape shape, const ClusterVariant& v) {
  const int width = max(v.pass2_width, v.z_pass == ClusterZPass::kLocalPairs ? v.pass3_width : 1);
  return width == 1 || (shape.nx % width == 0 && shape.no_seed_squared() <= kPairMaxNoSeed);
}

ClusterVariant cluster_default_variant(GridShape shape) {
  // Where the shape admits the passes on int16 halves: pass 2 on quads and pass 3 on pairs,
  // 8.50 ms against the envelope's 12.92 for 4096 forest worlds on an H200 (8.00 ms with pass 1
  // from the tables), or pass 2 on pairs (10.33 ms) where nx is even but not a multiple of 4
  // (bench/RESULTS.md). Pass 1 from the tables in every form: it was faster in each one timed.
  // The packed form also with column floors, repeated planes copied (across blocks too), pass 3's
  // metres from a table, paired stores and the computed planes balanced over the cluster: 3.49 ms
  // against 8.13 without them for 4096 forest worlds on an H100 (4.58 without the balance); each
  // applies only where the grid and the ESDF's alignment admit it. Pass 3 on quads and pass 1 on
  // the row's words only: 3.25 ms against 3.47 on pairs over 4 words; with plane2 in the pairs'
  // encoding, the table read without branches and the gather batched, 2.91; with the columns
  // pushed, 2.74 (H100, 2026-12-22); with the repeats compared in registers, the deal's words
  // stored and the columns pushed by bulk copies, 2.31 (H100, 2026-12-24).
  const ClusterVariant packed = cluster_packed_default();
  if (cluster_packing_accepts(shape, packed) &&
      cluster_layout(shape, smem_limit(), packed.max_cluster, 0, false).cluster > 0)
    return packed;
  ClusterVariant v;
  v.pass1_tables = v.pass1_fitted_words = true;  // pass 1's code is the packed default's
  // the envelope's column stacks need nz <= 255 and their shared memory; else the search
  if (shape.nz > 255 ||
      cluster_layout(shape, smem_limit(), v.max_cluster, shape.nz, false).cluster <= 0)
    v.z_pass = ClusterZPass::kLocalColumns;
  ClusterVariant pairs = v;
  pairs.pass2_width = 2;
  if (cluster_packing_accepts(shape, pairs)) return pairs;
  return v;
}

namespace {
// The layout `v` takes on `shape` on this device (the envelope's stacks, the distance table).
ClusterLayout layout_of(GridShape shape, const ClusterVariant& v) {
  const bool envelope = v.z_pass == ClusterZPass::kLocalEnvelope;
  return cluster_layout(shape, smem_limit(), v.max_cluster, envelope ? shape.nz : 0,
                        v.distance_table);
}
}  // namespace

int cluster_blocks_per_world(GridShape shape, const ClusterVariant& v) {
  return layout_of(shape, v).cluster;
}

void signed_edt_fused_cluster_cuda(const uint8_t* occupancy, float* esdf, int64_t n_envs,
                                   GridShape shape, float resolution_m,
                                   const ClusterVariant& variant, const int32_t* env_list) {
  if (variant.max_cluster < 1 || variant.max_cluster > 16)
    throw std::invalid_argument("signed_edt_fused_cluster_cuda: max_cluster outside 1..16");
  if (variant.last_pass < 1 || variant.last_pass > 3)
    throw std::invalid_argument("signed_edt_fused_cluster_cuda: last_pass outside 1..3");
  if (variant.pass2_width != 1 && variant.pass2_width != 2 && variant.pass2_width != 4)
    throw std::invalid_argument("signed_edt_fused_cluster_cuda: pass2_width " +
                                std::to_string(variant.pass2_width) + " is not 1, 2 or 4");
  if (variant.pass3_width != 2 && variant.pass3_width != 4)
    throw std::invalid_argument("signed_edt_fused_cluster_cuda: pass3_width " +
                                std::to_string(variant.pass3_width) + " is not 2 or 4");
  if (!cluster_packing_accepts(shape, variant))
    throw std::invalid_argument(
        "signed_edt_fused_cluster_cuda: passes on int16 halves need nx a multiple of the voxels a "
        "thread takes and nx^2 + ny^2 + nz^2 <= " +
        std::to_string(kPairMaxNoSeed) + ", got nx " + std::to_string(shape.nx) + " and " +
        std::to_string(shape.no_seed_squared()));
  if (variant.blocks_per_sm != 0 &&
      (variant.blocks_per_sm != 4 || variant.z_pass != ClusterZPass::kLocalPairs))
    throw std::invalid_argument("signed_edt_fused_cluster_cuda: blocks_per_sm " +
                                std::to_string(variant.blocks_per_sm) +
                                " is not 0, or 4 with the z pass on pairs");
  if (variant.idle_sleep_ns < 0 || variant.idle_sleep_ns > 1000000)
    throw std::invalid_argument("signed_edt_fused_cluster_cuda: idle_sleep_ns " +
                                std::to_string(variant.idle_sleep_ns) + " is outside 0..1000000");
  if (variant.phase_clocks && (variant.z_pass != ClusterZPass::kLocalPairs ||
                               variant.blocks_per_sm != 0 || variant.last_pass != 3))
    throw std::invalid_argument(
        "signed_edt_fused_cluster_cuda: phase_clocks need the z pass on pairs, blocks_per_sm 0 "
        "and last_pass 3");
  if (env_list && (variant.z_pass != ClusterZPass::kLocalPairs || variant.blocks_per_sm != 0 ||
                   variant.phase_clocks))
    throw std::invalid_argument(
        "signed_edt_fused_cluster_cuda: a list of worlds needs the z pass on pairs, "
        "blocks_per_sm 0 and no phase clocks");
  const bool envelope = variant.z_pass == ClusterZPass::kLocalEnvelope;
  if (envelope && shape.nz > 255)
    throw std::invalid_argument(
        "signed_edt_fused_cluster_cuda: the envelope z pass needs nz <= 255");
  ClusterLayout layout = layout_of(shape, variant);
  const size_t pack_bytes = variant.pass3_width == 4 ? alignof(float4) : alignof(float2);
  layout.pair_stores = variant.paired_stores && reinterpret_cast<uintptr_t>(esdf) % pack_bytes == 0;
  const int64_t blocks = n_envs * layout.cluster;
  if (layout.cluster <= 0 || blocks > int64_t(INT32_MAX))
    throw std::invalid_argument(
        "signed_edt_fused_cluster_cuda: grid or batch outside the fused kernel");
  const auto kernel = [&] {
    switch (variant.z_pass) {
      case ClusterZPass::kLocalColumns:
        return cluster_signed_edt_kernel<ClusterZPass::kLocalColumns>;
      case ClusterZPass::kLocalEnvelope:
        return cluster_signed_edt_kernel<ClusterZPass::kLocalEnvelope>;
      case ClusterZPass::kLocalPairs:
        if (env_list) return cluster_signed_edt_kernel<ClusterZPass::kLocalPairs, 0, false, true>;
        if (variant.phase_clocks)
          return cluster_signed_edt_kernel<ClusterZPass::kLocalPairs, 0, true>;
        return variant.blocks_per_sm == 4 ? cluster_signed_edt_kernel<ClusterZPass::kLocalPairs, 4>
                                          : cluster_signed_edt_kernel<ClusterZPass::kLocalPairs>;
      case ClusterZPass::kRemoteVoxels: break;
    }
    return cluster_signed_edt_kernel<ClusterZPass::kRemoteVoxels>;
  }();
  AEROBATCH_CUDA_CHECK(
      cudaFuncSetAttribute(kernel, cudaFuncAttributeMaxDynamicSharedMemorySize, int(layout.bytes)));
  if (layout.cluster > kPortableCluster)  // up to 16 blocks on an H100 / H200, opted into
    AEROBATCH_CUDA_CHECK(
        cudaFuncSetAttribute(kernel, cudaFuncAttributeNonPortableClusterSizeAllowed, 1));
  cudaLaunchConfig_t config = {};
  config.gridDim = dim3(unsigned(blocks));
  config.blockDim = dim3(kThreads);
  config.dynamicSmemBytes = layout.bytes;
  cudaLaunchAttribute attribute[1];
  attribute[0].id = cudaLaunchAttributeClusterDimension;
  attribute[0].val.clusterDim.x = unsigned(layout.cluster);
  attribute[0].val.clusterDim.y = 1;
  attribute[0].val.clusterDim.z = 1;
  config.attrs = attribute;
  config.numAttrs = 1;
  AEROBATCH_CUDA_CHECK(cudaLaunchKernelEx(&config, kernel, occupancy, esdf, shape, layout, variant,
                                          resolution_m, esdf_cap_m(shape, resolution_m), env_list));
  AEROBATCH_CUDA_CHECK_LAUNCH();
}

}  // namespace detail
}  // namespace aerobatch
