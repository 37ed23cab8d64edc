// The batched signed EDT equals a brute-force search on every voxel, for odd non-cubic grids at
// densities from empty to full, on every backend this build has.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "envs/esdf.h"
#include "host/buffer.h"
#include "kernels/esdf/edt_line.h"
#include "kernels/esdf/edt_pair_search.h"
#include "tests/support/backends.h"
#include "tests/support/brute_force_edt.h"

namespace aerobatch {
namespace {

struct Case {
  int nx, ny, nz;
  double density;
};

std::vector<uint8_t> random_occupancy(const Case& c, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<uint8_t> occ(size_t(c.nx) * c.ny * c.nz);
  for (auto& o : occ) o = u(rng) < c.density ? 1 : 0;
  if (c.density >= 1.0) std::fill(occ.begin(), occ.end(), 1);
  if (c.density <= 0.0) std::fill(occ.begin(), occ.end(), 0);
  return occ;
}

std::vector<float> run_edt(Backend b, const std::vector<uint8_t>& occ, int64_t n_envs, GridShape s,
                           float res, EdtMethod method = EdtMethod::kAuto) {
  Buffer<uint8_t> d_occ = buffer_from_host(b, occ);
  Buffer<float> d_out(b, int64_t(occ.size()));
  d_out.fill_bytes(0xFF);  // NaN: an unwritten voxel fails the comparison
  signed_edt(b, d_occ.data(), d_out.data(), n_envs, s, res, method);
  return d_out.to_host();
}

class EdtBruteForce : public ::testing::TestWithParam<Case> {};

TEST_P(EdtBruteForce, EqualsBruteForceOnEveryVoxel) {
  const Case c = GetParam();
  const float res = 0.25f;
  const GridShape s{c.nx, c.ny, c.nz};
  const std::vector<uint8_t> occ = random_occupancy(c, 1234u + uint32_t(c.nx * 7 + c.ny));
  const double cap = double(esdf_cap_m(s, res));
  const std::vector<double> ref = testing::brute_force_signed_m(occ, c.nx, c.ny, c.nz, res, cap);
  for (Backend b : testing::backends_under_test()) {
    const std::vector<float> got = run_edt(b, occ, 1, s, res);
    for (size_t v = 0; v < got.size(); ++v) {
      ASSERT_TRUE(std::isfinite(got[v])) << backend_name(b) << " voxel " << v;
      ASSERT_NEAR(got[v], ref[v], 1e-6 * std::fabs(ref[v]) + 1e-7)
          << backend_name(b) << " voxel " << v << " occ " << int(occ[v]);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Grids, EdtBruteForce,
                         ::testing::Values(Case{1, 1, 1, 0.0}, Case{1, 1, 1, 1.0},
                                           Case{1, 9, 1, 0.5}, Case{1, 31, 1, 0.01},
                                           Case{17, 5, 9, 0.0}, Case{17, 5, 9, 0.01},
                                           Case{17, 5, 9, 0.5}, Case{17, 5, 9, 0.99},
                                           Case{17, 5, 9, 1.0}, Case{37, 53, 29, 0.01},
                                           Case{37, 53, 29, 0.5}, Case{37, 53, 29, 0.99},
                                           Case{37, 53, 29, 0.0}, Case{37, 53, 29, 1.0},
                                           Case{3, 2, 40, 0.3}, Case{64, 1, 3, 0.05}),
                         [](const ::testing::TestParamInfo<Case>& param_info) {
                           const Case& c = param_info.param;
                           return std::to_string(c.nx) + "x" + std::to_string(c.ny) + "x" +
                                  std::to_string(c.nz) + "_d" +
                                  std::to_string(int(c.density * 100));
                         });

TEST(Edt, BatchedEqualsOneAtATime) {
  const GridShape s{11, 7, 5};
  const int n = 6;
  std::vector<uint8_t> all;
  for (int e = 0; e < n; ++e) {
    const std::vector<uint8_t> one = random_occupancy({11, 7, 5, 0.1 * e}, 99u + e);
    all.insert(all.end(), one.begin(), one.end());
  }
  for (Backend b : testing::backends_under_test()) {
    const std::vector<float> batched = run_edt(b, all, n, s, 0.5f);
    for (int e = 0; e < n; ++e) {
      const std::vector<uint8_t> one(all.begin() + e * s.voxels(),
                                     all.begin() + (e + 1) * s.voxels());
      const std::vector<float> alone = run_edt(b, one, 1, s, 0.5f);
      for (int64_t v = 0; v < s.voxels(); ++v)
        ASSERT_EQ(batched[size_t(e * s.voxels() + v)], alone[size_t(v)]) << "env " << e;
    }
  }
}

// The CPU's plane-runs passes (envs/esdf_plane_runs_cpu.cpp, the CPU's kAuto for batches of a
// world a thread or more): against brute force on every voxel and bit for bit against the
// portable passes, on worlds whose planes repeat in runs of random length (each run a fresh
// random plane; some worlds one plane throughout, some none repeated), empty and full worlds.
TEST(Edt, CpuPlaneRunsEqualBruteForceAndThePortablePasses) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (GridShape s : {GridShape{17, 5, 9}, GridShape{37, 23, 29}, GridShape{8, 8, 32},
                      GridShape{1, 1, 1}, GridShape{9, 1, 13}}) {
    const int64_t n_envs = 7;
    const size_t plane = size_t(s.nx) * s.ny;
    std::vector<uint8_t> occ(size_t(n_envs * s.voxels()));
    for (int64_t e = 0; e < n_envs; ++e) {
      const double density = e == 0 ? 0.0 : e == 1 ? 1.0 : 0.05 + 0.12 * double(e);
      for (int z = 0; z < s.nz;) {
        const int run = 1 + int(rng() % uint32_t(e % 3 == 0 ? s.nz : 4));
        uint8_t* first = occ.data() + (size_t(e) * s.nz + size_t(z)) * plane;
        for (size_t i = 0; i < plane; ++i) first[i] = u(rng) < density ? uint8_t(1 + rng() % 3) : 0;
        for (int k = 1; k < run && z + k < s.nz; ++k)
          std::copy(first, first + plane, first + size_t(k) * plane);
        z += run;
      }
    }
    const float res = 0.3f;
    const std::vector<float> portable =
        run_edt(Backend::kCpu, occ, n_envs, s, res, EdtMethod::kPortable);
    std::vector<float> runs(occ.size(), std::nanf(""));
    detail::signed_edt_plane_runs_cpu(occ.data(), runs.data(), n_envs, s, res);
    const std::string name =
        std::to_string(s.nx) + "x" + std::to_string(s.ny) + "x" + std::to_string(s.nz);
    for (size_t v = 0; v < occ.size(); ++v)
      ASSERT_EQ(std::memcmp(&runs[v], &portable[v], sizeof(float)), 0)
          << name << " voxel " << v << ": " << runs[v] << " vs " << portable[v];
    const double cap = double(esdf_cap_m(s, res));
    for (int64_t e = 0; e < n_envs; ++e) {
      const std::vector<uint8_t> one(occ.begin() + e * s.voxels(),
                                     occ.begin() + (e + 1) * s.voxels());
      const std::vector<double> ref =
          testing::brute_force_signed_m(one, s.nx, s.ny, s.nz, res, cap);
      for (int64_t v = 0; v < s.voxels(); ++v)
        ASSERT_NEAR(runs[size_t(e * s.voxels() + v)], ref[size_t(v)],
                    1e-6 * std::fabs(ref[size_t(v)]) + 1e-7)
            << name << " env " << e << " voxel " << v;
    }
    // the CPU's kAuto takes this form for such a batch, and so gives the same bits
    EXPECT_TRUE(detail::plane_runs_cpu_takes(s, 1 << 20));
    EXPECT_FALSE(detail::plane_runs_cpu_takes(GridShape{4, 4, 33}, 1 << 20));
  }
  EXPECT_THROW(detail::signed_edt_plane_runs_cpu(nullptr, nullptr, 1, GridShape{4, 4, 33}, 0.5f),
               std::invalid_argument);
}

// The line pass with f cached in the stack (EnvelopeEntry8, as the GPU's pass 3 runs it) writes
// its results over its input as they come and still gives, on every line, the minimum over the
// line computed here by brute force.
TEST(EdtLine, CachedEnvelopeInPlaceEqualsBruteForce) {
  std::mt19937 rng(7);
  const int32_t no_seed = 30000;
  std::vector<uint32_t> stack(255);
  for (int trial = 0; trial < 3000; ++trial) {
    const int32_t m = 1 + int32_t(rng() % 255);
    const double p_occ = double(rng() % 101) / 100.0;
    std::vector<bool> occ(static_cast<size_t>(m));
    std::vector<int32_t> in(static_cast<size_t>(m));
    for (int32_t u = 0; u < m; ++u) {
      occ[size_t(u)] = std::uniform_real_distribution<double>(0, 1)(rng) < p_occ;
      in[size_t(u)] = (rng() % 4 == 0) ? no_seed : int32_t(rng() % 3000);
    }
    std::vector<int32_t> want(static_cast<size_t>(m));
    for (int32_t u = 0; u < m; ++u) {
      int64_t best = no_seed;
      for (int32_t p = 0; p < m; ++p) {
        const int64_t f = occ[size_t(p)] == occ[size_t(u)] ? in[size_t(p)] : 0;
        best = std::min<int64_t>(best, f + int64_t(u - p) * (u - p));
      }
      want[size_t(u)] = int32_t(best);
    }
    std::vector<int32_t> line = in;  // overwritten in place
    edt_envelope_pass_by_runs<EnvelopeEntry8>(
        m, no_seed, [&](int32_t p) { return bool(occ[size_t(p)]); },
        [&](int32_t p) { return line[size_t(p)]; }, stack.data(), 1,
        [&](int32_t u, bool, int32_t v) { line[size_t(u)] = v; });
    ASSERT_EQ(line, want) << "line of " << m << ", occupancy " << p_occ;
  }
}

// The packed search (the cluster kernel's passes on pairs and quads, as int16 halves): each half
// equals, on every position of every line, the minimum over its own line computed here by brute
// force, up to the largest squared distance the halves may carry and for lines of every class mix.
// With `floored`, the search bounded by the line's floors (packed_line_floors), on lines whose
// values, every third trial, lie in a narrow band, as on a forest's z-columns: there the floors
// end searches early, and a wrong floor (the other class's, or one without the seeds' zeros)
// gives a wrong minimum.
template <int kWords>
void expect_packed_search_exact(uint32_t seed, bool floored) {
  constexpr int kLines = 2 * kWords;
  std::mt19937 rng(seed);
  int64_t settled_entries = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const int32_t n = 1 + int32_t(rng() % 128);
    const double p_occ = double(rng() % 101) / 100.0;
    const int32_t no_seed = trial % 5 == 0 ? kPairMaxNoSeed : 1 + int32_t(rng() % kPairMaxNoSeed);
    const bool banded = trial % 3 == 1;
    const int32_t band_low = 1 + int32_t(rng() % uint32_t(no_seed));
    std::vector<bool> occ[kLines];
    std::vector<int32_t> in[kLines];
    std::vector<PackedWords<kWords>> words(static_cast<size_t>(n), PackedWords<kWords>{});
    for (int h = 0; h < kLines; ++h) {
      occ[h].resize(size_t(n));
      in[h].resize(size_t(n));
      for (int32_t p = 0; p < n; ++p) {
        occ[h][size_t(p)] = std::uniform_real_distribution<double>(0, 1)(rng) < p_occ;
        in[h][size_t(p)] = banded             ? std::min(no_seed, band_low + int32_t(rng() % 3))
                           : (rng() % 4 == 0) ? no_seed
                                              : 1 + int32_t(rng() % uint32_t(no_seed));
        const uint16_t e = EdtPair16::encode(in[h][size_t(p)], occ[h][size_t(p)]);
        ASSERT_EQ(EdtPair16::value(e), in[h][size_t(p)]);
        ASSERT_EQ(EdtPair16::occupied(e), occ[h][size_t(p)]);
        const int shift = 16 * (h % 2);
        const uint32_t class_bit = uint32_t(in[h][size_t(p)]) | (occ[h][size_t(p)] ? 0x8000u : 0u);
        ASSERT_EQ(EdtPair16::from_class_bit(class_bit << shift), uint32_t(e) << shift);
        words[size_t(p)].w[h / 2] |= uint32_t(e) << shift;
      }
    }
    for (int32_t u = 0; u < n; ++u) {
      const auto line = [&](int32_t q) { return words[size_t(q / 3)]; };
      const PackedFloors<kWords> floors = packed_line_floors<kWords>(line, n, 3);
      const PackedWords<kWords> got = floored ? packed_line_search<kWords>(line, u, n, 3, floors)
                                              : packed_line_search<kWords>(line, u, n, 3);
      // settled: the search's result is the entry's own values (the plane-runs kernel then reuses
      // the metres of the plane below where its entry is the same)
      const bool settled = packed_search_settled<kWords>(words[size_t(u)], floors);
      settled_entries += settled;
      for (int h = 0; h < kLines; ++h) {
        if (settled) {
          ASSERT_EQ(int64_t((got.w[h / 2] >> (16 * (h % 2))) & 0xFFFFu), in[h][size_t(u)])
              << "a settled entry's search moved: line " << h << " at " << u;
        }
        int64_t best = in[h][size_t(u)];
        for (int32_t p = 0; p < n; ++p) {
          const int64_t f = occ[h][size_t(p)] == occ[h][size_t(u)] ? in[h][size_t(p)] : 0;
          best = std::min<int64_t>(best, f + int64_t(u - p) * (u - p));
        }
        ASSERT_EQ(int64_t((got.w[h / 2] >> (16 * (h % 2))) & 0xFFFFu), best)
            << "line " << h << " at " << u << " of a line of " << n << ", no_seed " << no_seed;
      }
    }
  }
  EXPECT_GT(settled_entries, 200);  // the banded lines settle often enough to check
}

TEST(EdtLine, PairSearchEqualsBruteForceOnBothLines) { expect_packed_search_exact<1>(11, false); }
TEST(EdtLine, QuadSearchEqualsBruteForceOnAllFourLines) {
  expect_packed_search_exact<2>(12, false);
}
TEST(EdtLine, FlooredPairSearchEqualsBruteForce) { expect_packed_search_exact<1>(13, true); }
TEST(EdtLine, FlooredQuadSearchEqualsBruteForce) { expect_packed_search_exact<2>(14, true); }

// The floors' point: on a line of one class and one value (a forest's z-column between trees)
// the floored search reads its own entry and stops, where the plain one walks the line until k^2
// reaches the value; on a line of two classes it still walks (both floors are 0 there).
TEST(EdtLine, FloorsEndTheSearchOfAUniformLineAtItsOwnEntry) {
  const int n = 24;
  for (const bool mixed : {false, true}) {
    std::vector<PackedWords<1>> words(size_t(n), PackedWords<1>{{0x00640064u}});  // 100, 100
    if (mixed) words[0].w[0] = EdtPair16::encode(100, true) | (0x64u << 16);
    int reads = 0;
    const auto line = [&](int q) {
      ++reads;
      return words[size_t(q)];
    };
    const PackedFloors<1> floors = packed_line_floors<1>(line, n, 1);
    EXPECT_EQ(floors.free.w[0], mixed ? 0x00640000u : 0x00640064u);
    reads = 0;
    const PackedWords<1> floored = packed_line_search<1>(line, 12, n, 1, floors);
    const int floored_reads = reads;
    reads = 0;
    const PackedWords<1> plain = packed_line_search<1>(line, 12, n, 1);
    EXPECT_EQ(floored.w[0], plain.w[0]);
    EXPECT_EQ(floored_reads, mixed ? 1 + 2 * 9 : 1) << "mixed " << mixed;
    EXPECT_EQ(reads, 1 + 2 * 9);  // probes at k = 1..9: k^2 reaches 100 at k = 10
  }
}

// The cluster kernel's distance table (ClusterVariant::distance_table) holds the free side's
// metres and negates them for occupied voxels: that must be the occupied side's float exactly,
// for every squared distance, inside and past the no-seed cap.
TEST(EdtLine, OccupiedMetresAreTheFreeMetresNegated) {
  for (const float res : {0.05f, 0.3f, 0.5f, 1.7f})
    for (const int32_t no_seed : {3, 700, 13376}) {
      const float cap = std::sqrt(float(no_seed)) * res;
      for (int32_t v = 0; v < 1024; ++v) {
        const float free_m = signed_distance_m(v, false, no_seed, res, cap);
        const float occupied_m = signed_distance_m(v, true, no_seed, res, cap);
        ASSERT_EQ(std::signbit(-free_m), std::signbit(occupied_m)) << v;
        ASSERT_EQ(-free_m, occupied_m) << "squared " << v << ", resolution " << res;
      }
    }
}

}  // namespace
}  // namespace aerobatch
