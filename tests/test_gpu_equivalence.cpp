// GPU == CPU, bit for bit: world generation (occupancy, ESDF, metadata) for every family, the
// signed EDT by every method on odd grids from empty to full, and field queries (distance and
// gradient) at random points inside and outside the grid. The CPU backend is the reference. Skips
// where this build or machine has no CUDA.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "envs/esdf.h"
#include "envs/families/params.h"
#include "envs/field_query.h"
#include "envs/world_batch.h"
#include "host/backend.h"
#include "host/buffer.h"
#include "kernels/esdf/edt_line.h"

namespace aerobatch {
namespace {

// The first element where two arrays differ bitwise, or -1.
template <class T>
int64_t first_mismatch(const std::vector<T>& a, const std::vector<T>& b) {
  if (a.size() != b.size()) return 0;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(&a[i], &b[i], sizeof(T)) != 0) return int64_t(i);
  return -1;
}

#define EXPECT_SAME_BITS(cpu, gpu, what)                                                \
  do {                                                                                  \
    const int64_t at_ = first_mismatch(cpu, gpu);                                       \
    EXPECT_EQ(at_, -1) << (what) << ": first mismatch at element " << at_ << " of "     \
                       << (cpu).size() << " (cpu " << +(cpu)[size_t(at_ < 0 ? 0 : at_)] \
                       << ", cuda " << +(gpu)[size_t(at_ < 0 ? 0 : at_)] << ")";        \
  } while (0)

// "NXxNYxNZ", for the failure messages
std::string shape_name(GridShape s) {
  return std::to_string(s.nx) + "x" + std::to_string(s.ny) + "x" + std::to_string(s.nz);
}

class GpuEquivalence : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!cuda_available()) GTEST_SKIP() << "no CUDA backend or device";
  }
};

// ---- world generation ---------------------------------------------------------------------------

TEST_F(GpuEquivalence, WorldsOfEveryFamily) {
  for (Family f :
       {Family::kEmpty, Family::kForest, Family::kWindow, Family::kBoxes, Family::kMaze}) {
    WorldSpec spec;
    spec.family = f;
    spec.seed = 1234;
    const std::string name = family_name(f);
    // the occupancy kernel alone, into poisoned buffers
    const int64_t n = 64;
    Buffer<uint8_t> occ_cpu(Backend::kCpu, n * spec.shape.voxels());
    Buffer<uint8_t> occ_gpu(Backend::kCuda, n * spec.shape.voxels());
    occ_cpu.fill_bytes(0xAB);
    occ_gpu.fill_bytes(0xAB);
    generate_occupancy(Backend::kCpu, spec, 3, n, occ_cpu.data());
    generate_occupancy(Backend::kCuda, spec, 3, n, occ_gpu.data());
    EXPECT_SAME_BITS(occ_cpu.to_host(), occ_gpu.to_host(), name + " occupancy");
    EXPECT_EQ(count_free_voxels(Backend::kCpu, occ_cpu.data(), n, spec.shape),
              count_free_voxels(Backend::kCuda, occ_gpu.data(), n, spec.shape))
        << name;

    // the whole batch: occupancy, ESDF and metadata
    const WorldBatch cpu = WorldBatch::generate(Backend::kCpu, spec, 3, n);
    const WorldBatch gpu = WorldBatch::generate(Backend::kCuda, spec, 3, n);
    EXPECT_SAME_BITS(cpu.occupancy().to_host(), gpu.occupancy().to_host(),
                     name + " batch occupancy");
    EXPECT_SAME_BITS(cpu.esdf().to_host(), gpu.esdf().to_host(), name + " batch esdf");
    ASSERT_EQ(cpu.info().size(), gpu.info().size());
    for (size_t e = 0; e < cpu.info().size(); ++e) {
      const WorldInfo &a = cpu.info()[e], &b = gpu.info()[e];
      EXPECT_EQ(a.index, b.index);
      EXPECT_EQ(a.free_voxels, b.free_voxels) << name << " env " << e;
      EXPECT_EQ(a.free_volume_m3, b.free_volume_m3) << name << " env " << e;
      EXPECT_EQ(std::memcmp(&a.scenario, &b.scenario, sizeof a.scenario), 0)
          << name << " env " << e;
    }
  }
}

// ---- the signed EDT -----------------------------------------------------------------------------

struct EdtCase {
  GridShape shape;
  double density;
};

std::vector<uint8_t> random_occupancy(int64_t n, double density, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<uint8_t> occ(static_cast<size_t>(n));
  for (auto& o : occ) o = density >= 1.0 ? 1 : (density <= 0.0 ? 0 : (u(rng) < density ? 1 : 0));
  return occ;
}

std::vector<float> edt(Backend b, const std::vector<uint8_t>& occ, int64_t n_envs, GridShape s,
                       float res, EdtMethod method) {
  Buffer<uint8_t> d_occ = buffer_from_host(b, occ);
  Buffer<float> d_out(b, int64_t(occ.size()));
  d_out.fill_bytes(0xFF);  // NaN
  signed_edt(b, d_occ.data(), d_out.data(), n_envs, s, res, method);
  return d_out.to_host();
}

// Every other form of the cluster kernel (detail::cluster_variants(), the ones bench_esdf times)
// must be exact too: each against `ref`.
void expect_cluster_variants_exact(const std::vector<float>& ref, const std::vector<uint8_t>& occ,
                                   int64_t n_envs, GridShape s, float res,
                                   const std::string& name) {
#if AEROBATCH_WITH_CUDA
  Buffer<uint8_t> d_occ = buffer_from_host(Backend::kCuda, occ);
  Buffer<float> d_out(Backend::kCuda, int64_t(occ.size()));
  for (const detail::NamedClusterVariant& v : detail::cluster_variants()) {
    if (!detail::cluster_packing_accepts(s, v.variant)) continue;
    d_out.fill_bytes(0xFF);  // NaN
    detail::signed_edt_fused_cluster_cuda(d_occ.data(), d_out.data(), n_envs, s, res, v.variant);
    EXPECT_SAME_BITS(ref, d_out.to_host(), name + ", cluster " + v.label);
  }
#else
  (void)ref, (void)occ, (void)n_envs, (void)s, (void)res, (void)name;  // no cluster kernel
#endif
}

// The plane-runs kernel (detail::signed_edt_plane_runs_cuda) against `ref`, in its forms: the
// default (2 blocks an SM, then 1 an SM for the worlds that did not fit, then the cluster
// kernel), without the second pass, at one block an SM alone, and at most 1 and 2 slots, where
// every world with more computed planes goes to the cluster kernel. The counts it reports must
// be the worlds whose computed planes (plane 0 and those differing from the plane below)
// outnumber each pass's slots.
void expect_runs_exact(const std::vector<float>& ref, const std::vector<uint8_t>& occ,
                       int64_t n_envs, GridShape s, float res, const std::string& name) {
#if AEROBATCH_WITH_CUDA
  if (!detail::plane_runs_edt_supported(s)) return;
  std::vector<int> computed(size_t(n_envs), 1);
  const size_t plane = size_t(s.nx) * s.ny;
  for (int64_t e = 0; e < n_envs; ++e)
    for (int z = 1; z < s.nz; ++z) {
      const uint8_t* p = occ.data() + (size_t(e) * s.nz + size_t(z)) * plane;
      for (size_t i = 0; i < plane; ++i)
        if ((p[i] != 0) != (p[i - plane] != 0)) {
          ++computed[size_t(e)];
          break;
        }
    }
  const auto more_than = [&](int slots) {
    int64_t n = 0;
    for (int c : computed) n += c > slots;
    return n;
  };
  Buffer<uint8_t> d_occ = buffer_from_host(Backend::kCuda, occ);
  Buffer<float> d_out(Backend::kCuda, int64_t(occ.size()));
  for (detail::RunsVariant v : {detail::RunsVariant{2, 0, true}, detail::RunsVariant{2, 0, false},
                                detail::RunsVariant{1, 0, true}, detail::RunsVariant{2, 1, true},
                                detail::RunsVariant{2, 2, true}}) {
    const int slots = detail::plane_runs_layout(s, v).slots;
    detail::RunsVariant wide = v;
    wide.blocks_per_sm = 1;
    const int wide_slots = detail::plane_runs_layout(s, wide).slots;
    ASSERT_GT(slots, 0) << name;
    const bool second = v.second_pass && v.blocks_per_sm == 2 && wide_slots > slots;
    d_out.fill_bytes(0xFF);  // NaN
    detail::RunsCounts counts{-1, -1};
    detail::signed_edt_plane_runs_cuda(d_occ.data(), d_out.data(), n_envs, s, res, v, &counts);
    const std::string form = name + ", plane runs, " + std::to_string(v.blocks_per_sm) +
                             " an SM, " + std::to_string(slots) + " slots" +
                             (second ? ", then " + std::to_string(wide_slots) : "");
    EXPECT_SAME_BITS(ref, d_out.to_host(), form);
    EXPECT_EQ(counts.one_an_sm, second ? more_than(slots) : 0) << form;
    EXPECT_EQ(counts.cluster, more_than(second ? wide_slots : slots)) << form;
  }
#else
  (void)ref, (void)occ, (void)n_envs, (void)s, (void)res, (void)name;  // no CUDA kernel
#endif
}

// A fused method on the CUDA backend: equal to `ref` where `supported`, else refused by
// signed_edt with invalid_argument. Returns `supported`.
bool expect_fused_method(const std::vector<float>& ref, const std::vector<uint8_t>& occ,
                         int64_t n_envs, GridShape s, float res, EdtMethod method, bool supported,
                         const std::string& name) {
  if (supported)
    EXPECT_SAME_BITS(ref, edt(Backend::kCuda, occ, n_envs, s, res, method), name);
  else
    EXPECT_THROW(edt(Backend::kCuda, occ, n_envs, s, res, method), std::invalid_argument) << name;
  return supported;
}

TEST_F(GpuEquivalence, SignedEdtEveryMethodOddGrids) {
  const int64_t n_envs = 32;
  const float res = 0.3f;
  int fused_cases = 0, cluster_cases = 0, runs_cases = 0;
  for (GridShape s :
       {GridShape{17, 5, 9}, GridShape{37, 53, 29}, GridShape{38, 53, 29}, GridShape{36, 53, 29},
        GridShape{80, 80, 24}, GridShape{64, 48, 22}, GridShape{1, 1, 1}, GridShape{38, 20, 61}}) {
    // 38, 36: packed pass 2, partial tiles; nz 61: more planes than a 32-bit mask has bits
    for (double density : {0.0, 0.01, 0.5, 0.99, 1.0}) {
      const std::string name = shape_name(s) + " density " + std::to_string(density);
      const std::vector<uint8_t> occ =
          random_occupancy(n_envs * s.voxels(), density, uint32_t(s.nx * 131 + s.ny * 7 + s.nz));
      const std::vector<float> ref = edt(Backend::kCpu, occ, n_envs, s, res, EdtMethod::kPortable);
      for (float v : ref) ASSERT_TRUE(v == v) << name << ": CPU left a NaN";
      EXPECT_SAME_BITS(ref, edt(Backend::kCpu, occ, n_envs, s, res, EdtMethod::kAuto),
                       name + " cpu auto");
      EXPECT_SAME_BITS(ref, edt(Backend::kCuda, occ, n_envs, s, res, EdtMethod::kPortable),
                       name + " cuda portable");
      EXPECT_SAME_BITS(ref, edt(Backend::kCuda, occ, n_envs, s, res, EdtMethod::kAuto),
                       name + " cuda auto");
      if (expect_fused_method(ref, occ, n_envs, s, res, EdtMethod::kFused, fused_edt_supported(s),
                              name + " cuda fused"))
        ++fused_cases;
      if (expect_fused_method(ref, occ, n_envs, s, res, EdtMethod::kFusedCluster,
                              fused_cluster_edt_supported(s), name + " cuda fused cluster")) {
        ++cluster_cases;
        expect_cluster_variants_exact(ref, occ, n_envs, s, res, name);
      }
      if (expect_fused_method(ref, occ, n_envs, s, res, EdtMethod::kFusedRuns,
                              fused_runs_edt_supported(s, nullptr, nullptr),
                              name + " cuda plane runs")) {
        ++runs_cases;
        expect_runs_exact(ref, occ, n_envs, s, res, name);
      }
    }
  }
  EXPECT_TRUE(fused_cluster_edt_supported(GridShape{80, 80, 24}));
  EXPECT_GT(cluster_cases, 0);
  EXPECT_TRUE(fused_runs_edt_supported(GridShape{80, 80, 24}, nullptr, nullptr));
  EXPECT_GT(runs_cases, 0);
  // the default world grid is what the fused kernel is for
  EXPECT_TRUE(fused_edt_supported(GridShape{80, 80, 24}));
  EXPECT_GT(fused_cases, 0);
}

TEST_F(GpuEquivalence, SignedEdtMixedDensityBatch) {
  // one batch whose envs run from empty to full, so neighbouring envs of a launch differ
  const GridShape s{37, 53, 29};
  const int64_t n_envs = 11;
  std::vector<uint8_t> occ;
  for (int64_t e = 0; e < n_envs; ++e) {
    const std::vector<uint8_t> one =
        random_occupancy(s.voxels(), 0.1 * double(e), 40u + uint32_t(e));
    occ.insert(occ.end(), one.begin(), one.end());
  }
  const std::vector<float> ref = edt(Backend::kCpu, occ, n_envs, s, 0.25f, EdtMethod::kPortable);
  EXPECT_SAME_BITS(ref, edt(Backend::kCuda, occ, n_envs, s, 0.25f, EdtMethod::kPortable),
                   std::string("mixed portable"));
  EXPECT_SAME_BITS(ref, edt(Backend::kCuda, occ, n_envs, s, 0.25f, EdtMethod::kAuto),
                   std::string("mixed auto"));
  if (fused_cluster_edt_supported(s)) {
    EXPECT_SAME_BITS(ref, edt(Backend::kCuda, occ, n_envs, s, 0.25f, EdtMethod::kFusedCluster),
                     std::string("mixed cluster"));
    expect_cluster_variants_exact(ref, occ, n_envs, s, 0.25f, "mixed");
  }
}

// z-planes repeated in runs of random length, each run a fresh random plane: runs cross the
// cluster blocks' plane boundaries, and some worlds repeat one plane throughout (as a forest or a
// maze does below its tops). The cluster kernel copies a repeated plane's passes 1 and 2 from
// the plane below it (ClusterVariant::copy_repeated_planes).
std::vector<uint8_t> repeated_plane_occupancy(int64_t n_envs, GridShape s, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<uint8_t> occ(size_t(n_envs * s.voxels()));
  const size_t plane = size_t(s.nx) * s.ny;
  for (int64_t e = 0; e < n_envs; ++e) {
    const double density = 0.02 + 0.15 * double(e);
    int z = 0;
    while (z < s.nz) {
      const int run = 1 + int(rng() % uint32_t(e % 3 == 0 ? s.nz : 4));
      uint8_t* first = occ.data() + (size_t(e) * s.nz + size_t(z)) * plane;
      for (size_t i = 0; i < plane; ++i) first[i] = u(rng) < density ? 1 : 0;
      for (int k = 1; k < run && z + k < s.nz; ++k)
        std::copy(first, first + plane, first + size_t(k) * plane);
      z += run;
    }
  }
  return occ;
}

// The CPU's portable field of `occ` (resolution 0.2 m), the CUDA default checked against it.
std::vector<float> reference_checking_auto(const std::vector<uint8_t>& occ, int64_t n_envs,
                                           GridShape s, const std::string& name) {
  const std::vector<float> ref = edt(Backend::kCpu, occ, n_envs, s, 0.2f, EdtMethod::kPortable);
  EXPECT_SAME_BITS(ref, edt(Backend::kCuda, occ, n_envs, s, 0.2f, EdtMethod::kAuto),
                   name + " auto");
  return ref;
}

TEST_F(GpuEquivalence, SignedEdtRepeatedPlanes) {
  // 64 x 48 x 22: pushed columns where the last block holds one plane, the planes compared in
  // registers (three a block)
  for (GridShape s : {GridShape{80, 80, 24}, GridShape{64, 48, 22}, GridShape{37, 53, 29},
                      GridShape{38, 20, 61}}) {
    const int64_t n_envs = 6;
    const std::vector<uint8_t> occ = repeated_plane_occupancy(n_envs, s, 5u + uint32_t(s.nz));
    const std::string name = shape_name(s) + " repeated planes";
    const std::vector<float> ref = reference_checking_auto(occ, n_envs, s, name);
#if AEROBATCH_WITH_CUDA
    // into an ESDF 4 bytes off 8-byte alignment: pass 3 on pairs then stores its floats singly
    std::vector<detail::NamedClusterVariant> forms = detail::cluster_variants();
    forms.push_back({"default", "default", detail::cluster_default_variant(s)});
    for (const detail::NamedClusterVariant& v : forms) {
      if (!v.variant.paired_stores || !detail::cluster_packing_accepts(s, v.variant) ||
          !fused_cluster_edt_supported(s))
        continue;
      Buffer<uint8_t> d_occ = buffer_from_host(Backend::kCuda, occ);
      Buffer<float> d_out(Backend::kCuda, int64_t(occ.size()) + 1);
      d_out.fill_bytes(0xFF);  // NaN
      detail::signed_edt_fused_cluster_cuda(d_occ.data(), d_out.data() + 1, n_envs, s, 0.2f,
                                            v.variant);
      std::vector<float> got = d_out.to_host();
      got.erase(got.begin());
      EXPECT_SAME_BITS(ref, got, name + ", cluster " + v.label + ", unaligned");
    }
#endif
    if (fused_cluster_edt_supported(s)) {
      EXPECT_SAME_BITS(ref, edt(Backend::kCuda, occ, n_envs, s, 0.2f, EdtMethod::kFusedCluster),
                       name + " cluster");
      expect_cluster_variants_exact(ref, occ, n_envs, s, 0.2f, name);
    }
    expect_runs_exact(ref, occ, n_envs, s, 0.2f, name);
  }
}

// A small batch for compute-sanitizer (tools/device_stages.sh sanitize_edt): racecheck ran past
// 200 s on SignedEdtRepeatedPlanes alone. Two worlds a shape, the default and the forms whose
// barriers and shared-memory uses differ from it; still checked against the CPU.
TEST_F(GpuEquivalence, SignedEdtSmallBatchForSanitizers) {
  for (GridShape s : {GridShape{80, 80, 24}, GridShape{38, 20, 61}}) {
    const int64_t n_envs = 2;
    const std::vector<uint8_t> occ = repeated_plane_occupancy(n_envs, s, 11u + uint32_t(s.nz));
    const std::string name = shape_name(s) + " small batch";
    const std::vector<float> ref = reference_checking_auto(occ, n_envs, s, name);
#if AEROBATCH_WITH_CUDA
    if (!fused_cluster_edt_supported(s)) continue;
    Buffer<uint8_t> d_occ = buffer_from_host(Backend::kCuda, occ);
    Buffer<float> d_out(Backend::kCuda, int64_t(occ.size()));
    // by key, each of which must exist: a renamed form fails here instead of dropping out
    const std::vector<detail::NamedClusterVariant> all = detail::cluster_variants();
    int forms = 0;
    for (const char* key :
         {"unbalanced", "pull_columns", "staged_repeats", "deal_barrier", "stored_pushes",
          "pass3_pairs", "rows_envelope", "remote_z", "column_floors"}) {
      const auto it = std::find_if(all.begin(), all.end(),
                                   [&](const auto& v) { return std::string(v.key) == key; });
      ASSERT_NE(it, all.end()) << "no cluster form " << key;
      const detail::NamedClusterVariant& v = *it;
      if (!detail::cluster_packing_accepts(s, v.variant)) continue;
      ++forms;
      d_out.fill_bytes(0xFF);  // NaN
      detail::signed_edt_fused_cluster_cuda(d_occ.data(), d_out.data(), n_envs, s, 0.2f, v.variant);
      EXPECT_SAME_BITS(ref, d_out.to_host(), name + ", cluster " + v.label);
    }
    EXPECT_GE(forms, 2) << name;  // the envelope and remote z take every shape
#endif
    expect_runs_exact(ref, occ, n_envs, s, 0.2f, name);
  }
}

// bench_esdf splits the cluster kernel's time by pass from its prefixes (ClusterVariant::
// last_pass): stopped after pass 1 it must store the 1-D transform along x, after pass 2 the 2-D
// transform of each z-plane, both brute force here (nearest other-class voxel in the row or plane);
// with pass 2 on pairs too, whose pass 1 stores another encoding.
TEST_F(GpuEquivalence, ClusterPassPrefixesAreTheRowAndPlaneTransforms) {
#if AEROBATCH_WITH_CUDA
  const float res = 0.25f;
  for (GridShape s : {GridShape{37, 53, 29}, GridShape{38, 53, 29}, GridShape{36, 53, 29},
                      GridShape{80, 80, 24}}) {
    if (!fused_cluster_edt_supported(s)) continue;
    // one world of random planes, then worlds of planes repeated in runs, copied rather than
    // computed in the forms with copy_repeated_planes
    const int64_t n_envs = 4;
    std::vector<uint8_t> occ = random_occupancy(s.voxels(), 0.05, 77u + uint32_t(s.nx));
    const std::vector<uint8_t> runs = repeated_plane_occupancy(n_envs - 1, s, 78u + uint32_t(s.nx));
    occ.insert(occ.end(), runs.begin(), runs.end());
    Buffer<uint8_t> d_occ = buffer_from_host(Backend::kCuda, occ);
    Buffer<float> d_out(Backend::kCuda, int64_t(occ.size()));
    const int32_t no_seed = s.no_seed_squared();
    // pass 2 of 1, 2 and 4 voxels a thread, each with repeated planes computed and copied
    for (int form = 0; form < 12; ++form) {
      const int last = 1 + form % 2;
      detail::ClusterVariant v = detail::cluster_default_variant(s);
      v.last_pass = last;
      v.pass2_width = 1 << (form / 2 % 3);
      v.copy_repeated_planes = form >= 6;
      if (!detail::cluster_packing_accepts(s, v)) {
        EXPECT_THROW(
            detail::signed_edt_fused_cluster_cuda(d_occ.data(), d_out.data(), n_envs, s, res, v),
            std::invalid_argument);
        continue;
      }
      d_out.fill_bytes(0xFF);  // NaN
      detail::signed_edt_fused_cluster_cuda(d_occ.data(), d_out.data(), n_envs, s, res, v);
      const std::vector<float> got = d_out.to_host();
      std::vector<float> want(got.size());
      for (int64_t e = 0; e < n_envs; ++e)
        for (int z = 0; z < s.nz; ++z)
          for (int y = 0; y < s.ny; ++y)
            for (int x = 0; x < s.nx; ++x) {
              const auto at = [&](int xx, int yy) {
                return ((e * s.nz + z) * s.ny + yy) * int64_t(s.nx) + xx;
              };
              const bool mine = occ[size_t(at(x, y))] != 0;
              int32_t best = no_seed;
              for (int yy = last == 1 ? y : 0; yy <= (last == 1 ? y : s.ny - 1); ++yy)
                for (int xx = 0; xx < s.nx; ++xx)
                  if ((occ[size_t(at(xx, yy))] != 0) != mine)
                    best = std::min(best, (xx - x) * (xx - x) + (yy - y) * (yy - y));
              want[size_t(at(x, y))] =
                  signed_distance_m(best, mine, no_seed, res, esdf_cap_m(s, res));
            }
      EXPECT_SAME_BITS(want, got,
                       "pass 2 width " + std::to_string(v.pass2_width) +
                           ", cluster stopped after pass " + std::to_string(last) +
                           (v.copy_repeated_planes ? ", repeated planes copied, " : ", ") +
                           shape_name(s));
    }
    detail::ClusterVariant bad;
    bad.last_pass = 4;
    EXPECT_THROW(
        detail::signed_edt_fused_cluster_cuda(d_occ.data(), d_out.data(), n_envs, s, res, bad),
        std::invalid_argument);
  }
#else
  GTEST_SKIP() << "no cluster kernel in this build";
#endif
}

// ---- field queries ------------------------------------------------------------------------------

TEST_F(GpuEquivalence, FieldQueries) {
  WorldSpec spec;
  spec.family = Family::kForest;
  spec.seed = 99;
  spec.origin_m = make_vec3(-7.3f, 2.1f, -0.4f);  // not dyadic: rounding in the grid coordinate
  const int64_t n_envs = 8, per_env = 50000;
  const WorldBatch batch = WorldBatch::generate(Backend::kCpu, spec, 0, n_envs);
  Buffer<float> esdf_gpu(Backend::kCuda, batch.esdf().size());
  esdf_gpu.copy_from(batch.esdf());
  EsdfBatchView view_gpu = batch.view();
  view_gpu.distance_m = esdf_gpu.data();

  const Vec3 lo = spec.low_m(), hi = spec.high_m();
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> ux(lo.x - 3.0, hi.x + 3.0), uy(lo.y - 3.0, hi.y + 3.0),
      uz(lo.z - 3.0, hi.z + 3.0);
  std::vector<float> pts;
  for (int64_t q = 0; q < n_envs * per_env; ++q)
    pts.insert(pts.end(), {float(ux(rng)), float(uy(rng)), float(uz(rng))});
  // a few exact voxel centres and grid corners too
  for (int a = 0; a < 3 * 64; ++a) pts[size_t(a)] = float(int(a % 7)) * spec.resolution_m;

  const auto run = [&](Backend b, const EsdfBatchView& view, std::vector<float>* grad) {
    Buffer<float> d_pts = buffer_from_host(b, pts);
    Buffer<float> d_dist(b, n_envs * per_env), d_grad(b, n_envs * per_env * 3);
    d_dist.fill_bytes(0xFF);
    d_grad.fill_bytes(0xFF);
    query_field(b, view, d_pts.data(), per_env, d_dist.data(), d_grad.data());
    *grad = d_grad.to_host();
    return d_dist.to_host();
  };
  std::vector<float> grad_cpu, grad_gpu;
  const std::vector<float> dist_cpu = run(Backend::kCpu, batch.view(), &grad_cpu);
  const std::vector<float> dist_gpu = run(Backend::kCuda, view_gpu, &grad_gpu);
  for (float v : dist_cpu) ASSERT_TRUE(v == v) << "CPU left a NaN";
  for (float v : grad_cpu) ASSERT_TRUE(v == v) << "CPU left a NaN";
  EXPECT_SAME_BITS(dist_cpu, dist_gpu, std::string("query distance"));
  EXPECT_SAME_BITS(grad_cpu, grad_gpu, std::string("query gradient"));

  // distance only (null gradient) gives the same distances
  Buffer<float> d_pts = buffer_from_host(Backend::kCuda, pts);
  Buffer<float> d_dist(Backend::kCuda, n_envs * per_env);
  d_dist.fill_bytes(0xFF);
  query_field(Backend::kCuda, view_gpu, d_pts.data(), per_env, d_dist.data(), nullptr);
  EXPECT_SAME_BITS(dist_cpu, d_dist.to_host(), std::string("query distance without gradient"));
}

}  // namespace
}  // namespace aerobatch
