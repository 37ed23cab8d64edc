// The aerobatch program end to end: every bad input fails with a non-zero exit code, exactly one
// line on stderr that starts with "error:" and names the flag or field, and nothing left in the
// output folder; the success paths write what they say (shapes, metadata, bitwise agreement
// between --first slices, the ESDF of given occupancy equal to a brute-force search).
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "host/backend.h"
#include "host/npy.h"
#include "kernels/esdf/grid.h"
#include "tests/support/brute_force_edt.h"
#include "tests/support/cli_fixture.h"

namespace aerobatch {
namespace {

namespace fs = std::filesystem;
using testing::CliRun;
using testing::read_text;

// Each test gets a folder with in/ (inputs), out/ (where outputs go) and log/ (captured streams).
class Cli : public testing::CliFixture {
 protected:
  void expect_error(const std::vector<std::string>& args, const std::string& names) {
    expect_failure(args, names);
  }
};

// ---- worlds: errors -----------------------------------------------------------------------------

TEST_F(Cli, WorldsErrors) {
  const std::string x = out("x.npy");
  const std::vector<std::string> base = {"worlds", "--family", "forest", "--out", x};
  const auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = base;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  expect_error({"worlds", "--out", x}, "--family");
  expect_error({"worlds", "--family", "forest"}, "--out");
  expect_error(with({"--bogus", "1"}), "--bogus");
  expect_error(with({"--bogus"}), "--bogus");
  for (const char* c : {"0", "-5", "abc", "1e3", "", "2.5"})
    expect_error(with({"--count", c}), "--count");
  for (const char* d : {"80,80", "0,5,5", "5,5,99999", "a,b,c", "80,80,24,3", "80,,24", "1,80,24"})
    expect_error(with({"--dims", d}), "--dims");
  // a grid too thin for the scenario's clearance on one axis
  expect_error(with({"--dims", "80,80,3"}), "--dims");
  for (const char* r : {"0", "-1", "nan", "inf", "1e-50", "abc"})
    expect_error(with({"--resolution", r}), "--resolution");
  // positive but too fine for the scenario: the message gives the value, not 0.000000
  expect_error(with({"--resolution", "1e-30"}), "--dims: got 80,80,24 at 1e-30 m");
  expect_error(with({"--seed", "-1"}), "--seed");
  expect_error(with({"--seed", "18446744073709551616"}), "--seed");
  // leading white space or a sign: strtoull reads " -1" as 2^64 - 1, strtoll skips the space of
  // " 5" though it stops at the one of "5 "
  for (const char* v : {" -1", "+5", " 5", "5 "}) expect_error(with({"--seed", v}), "--seed");
  for (const char* v : {" 2", "2 "}) expect_error(with({"--count", v}), "--count");
  expect_error(with({"--dims", " 80,80,24"}), "--dims");
  expect_error(with({"--dims", "80, 80,24"}), "--dims");
  expect_error(with({"--resolution", " 0.5"}), "--resolution");
  expect_error(with({"--param", "spacing= 4"}), "--param spacing");
  expect_error(with({"--first", "-1"}), "--first");
  expect_error(with({"--backend", "gpu"}), "--backend");
  if (!cuda_available()) expect_error(with({"--backend", "cuda"}), "--backend");
  expect_error({"worlds", "--family", "tree", "--out", x}, "--family");
  expect_error(with({"--param", "nope=1"}), "--param");
  expect_error(with({"--param", "spacing=-3"}), "--param spacing");
  expect_error(with({"--param", "spacing"}), "--param");
  expect_error(with({"--param", "spacing=abc"}), "--param spacing");
  expect_error(with({"--param", "cell=4"}), "--param");  // a maze parameter, not a forest one
  expect_error({"worlds", "--family", "forest", "--out", out("missing/x.npy")}, "--out");
  expect_error({"worlds", "--family", "forest", "--out", out("")}, "--out");  // a folder
  // FILE.json is the metadata's own name: the tensor would be overwritten by it
  expect_error({"worlds", "--family", "forest", "--out", out("x.json")}, "--out");
  expect_error(with({"--count", "100000000"}), "--count");  // cannot fit in memory
  expect_error(with({"--count", "1099511627776", "--dims", "4096,4096,4096"}), "--count");
  // the last world's index would pass 2^64 - 1
  expect_error(with({"--first", "18446744073709551615", "--count", "2"}), "--first");
  expect_error({"nonsense"}, "subcommand");
}

// ---- esdf: errors -------------------------------------------------------------------------------

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream o(path, std::ios::binary);
  o.write(bytes.data(), std::streamsize(bytes.size()));
}

TEST_F(Cli, EsdfErrors) {
  const std::string y = out("y.npy");
  const auto esdf = [&](const std::string& occ, const std::string& res = "0.5") {
    return std::vector<std::string>{"esdf", "--occupancy", occ, "--resolution", res, "--out", y};
  };
  const std::vector<uint8_t> bytes(2 * 3 * 4 * 5 * 6, 1);
  write_npy(in("good.npy"), NpyDtype::kUint8, {4, 5, 6}, bytes.data());
  write_bytes(in("text.npy"), "this is not a numpy file\n");
  write_npy(in("truncated.npy"), NpyDtype::kUint8, {4, 5, 6}, bytes.data());
  fs::resize_file(in("truncated.npy"), fs::file_size(in("truncated.npy")) - 10);
  write_npy(in("float32.npy"), NpyDtype::kFloat32, {4, 5, 6}, std::vector<float>(120).data());
  write_npy(in("rank2.npy"), NpyDtype::kUint8, {5, 6}, bytes.data());
  write_npy(in("rank5.npy"), NpyDtype::kUint8, {2, 3, 4, 5, 6}, bytes.data());
  write_npy(in("zero.npy"), NpyDtype::kUint8, {0, 5, 6}, nullptr);
  write_npy(in("zero_env.npy"), NpyDtype::kUint8, {0, 4, 5, 6}, nullptr);

  expect_error(esdf(in("missing.npy")), "--occupancy");
  expect_error(esdf(in("text.npy")), "--occupancy");
  expect_error(esdf(in("truncated.npy")), "--occupancy");
  expect_error(esdf(in("float32.npy")), "--occupancy");
  expect_error(esdf(in("rank2.npy")), "--occupancy");
  expect_error(esdf(in("rank5.npy")), "--occupancy");
  expect_error(esdf(in("zero.npy")), "--occupancy");
  expect_error(esdf(in("zero_env.npy")), "--occupancy");
  expect_error(esdf(root_.string() + "/in"), "--occupancy");  // a folder, not a file
  for (const char* r : {"0", "-1", "nan", "inf", "abc"})
    expect_error(esdf(in("good.npy"), r), "--resolution");
  expect_error({"esdf", "--occupancy", in("good.npy"), "--resolution", "0.5"}, "--out");
  expect_error({"esdf", "--resolution", "0.5", "--out", y}, "--occupancy");
  expect_error({"esdf", "--occupancy", in("good.npy"), "--out", y}, "--resolution");
  expect_error(
      {"esdf", "--occupancy", in("good.npy"), "--resolution", "0.5", "--out", out("missing/y.npy")},
      "--out");
  std::vector<std::string> gpu = esdf(in("good.npy"));
  gpu.insert(gpu.end(), {"--backend", "gpu"});
  expect_error(gpu, "--backend");
  // the inputs are untouched and nothing was added beside them
  EXPECT_EQ(entries("in").size(), 8u);
}

// ---- success paths ------------------------------------------------------------------------------

void expect_success(const CliRun& r) {
  EXPECT_EQ(r.exit_code, 0) << r.command << "\nstderr: " << r.err;
  EXPECT_EQ(r.err, "") << r.command;
}

TEST_F(Cli, WorldsWritesTensorAndMetadata) {
  const CliRun r = run({"worlds", "--family", "forest", "--count", "3", "--out", out("X.npy")});
  expect_success(r);
  EXPECT_NE(r.out.find("X.npy"), std::string::npos) << r.out;
  const NpyArray a = read_npy(out("X.npy"), "X.npy");
  EXPECT_EQ(a.dtype, NpyDtype::kFloat32);
  EXPECT_EQ(a.shape, (std::vector<int64_t>{3, 24, 80, 80}));
  ASSERT_EQ(a.data.size(), size_t(3 * 24 * 80 * 80 * 4));
  const GridShape s{80, 80, 24};
  const float cap = esdf_cap_m(s, 0.5f);
  std::vector<float> v(a.data.size() / 4);
  std::memcpy(v.data(), a.data.data(), a.data.size());
  int64_t negative = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    ASSERT_TRUE(std::isfinite(v[i])) << "element " << i;
    ASSERT_LE(std::fabs(v[i]), cap) << "element " << i;
    negative += v[i] < 0.0f ? 1 : 0;
  }
  EXPECT_GT(negative, 0);  // a forest has obstacles

  const nlohmann::json doc = nlohmann::json::parse(read_text(out("X.json")));
  ASSERT_TRUE(doc.contains("envs"));
  ASSERT_EQ(doc["envs"].size(), 3u);
  EXPECT_EQ(doc["shape"], nlohmann::json::array({3, 24, 80, 80}));
  for (size_t e = 0; e < 3; ++e) {
    const nlohmann::json& env = doc["envs"][e];
    for (const char* key : {"resolution", "origin", "dims", "family", "seed", "start", "goal"})
      EXPECT_TRUE(env.contains(key)) << "env " << e << " lacks " << key;
    EXPECT_EQ(env["index"], e);
    EXPECT_EQ(env["family"], "forest");
    EXPECT_EQ(env["dims"], nlohmann::json::array({80, 80, 24}));
    EXPECT_EQ(env["resolution"].get<float>(), 0.5f);
  }
  // exactly the two outputs: no temporaries
  std::vector<std::string> names = entries("out");
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"X.json", "X.npy"}));

  // --first 2 --count 1 is env 2 of the batch, bit for bit
  expect_success(run({"worlds", "--family", "forest", "--first", "2", "--count", "1", "--quiet",
                      "--out", out("one.npy")}));
  const NpyArray one = read_npy(out("one.npy"), "one.npy");
  EXPECT_EQ(one.shape, (std::vector<int64_t>{1, 24, 80, 80}));
  const size_t world_bytes = size_t(24 * 80 * 80 * 4);
  ASSERT_EQ(one.data.size(), world_bytes);
  EXPECT_EQ(std::memcmp(one.data.data(), a.data.data() + 2 * world_bytes, world_bytes), 0);
  const nlohmann::json one_doc = nlohmann::json::parse(read_text(out("one.json")));
  ASSERT_EQ(one_doc["envs"].size(), 1u);
  EXPECT_EQ(one_doc["envs"][0]["index"], 2);
  EXPECT_EQ(one_doc["envs"][0]["start"], doc["envs"][2]["start"]);
  EXPECT_EQ(one_doc["envs"][0]["goal"], doc["envs"][2]["goal"]);
}

std::vector<uint8_t> random_bytes(size_t n, double density, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<uint8_t> v(n);
  for (auto& b : v) b = u(rng) < density ? 1 : 0;
  return v;
}

// out: the ESDF file's values; checked per env against the brute-force reference.
void expect_brute_force(const NpyArray& got, const std::vector<uint8_t>& occ, int64_t n_envs,
                        int nx, int ny, int nz, double res) {
  ASSERT_EQ(got.dtype, NpyDtype::kFloat32);
  const int64_t voxels = int64_t(nx) * ny * nz;
  ASSERT_EQ(got.data.size(), size_t(n_envs * voxels * 4));
  std::vector<float> v(size_t(n_envs * voxels));
  std::memcpy(v.data(), got.data.data(), got.data.size());
  const double cap = double(esdf_cap_m(GridShape{nx, ny, nz}, float(res)));
  for (int64_t e = 0; e < n_envs; ++e) {
    const std::vector<uint8_t> one(occ.begin() + e * voxels, occ.begin() + (e + 1) * voxels);
    const std::vector<double> ref = testing::brute_force_signed_m(one, nx, ny, nz, res, cap);
    for (int64_t i = 0; i < voxels; ++i) {
      const float g = v[size_t(e * voxels + i)];
      ASSERT_TRUE(std::isfinite(g)) << "env " << e << " voxel " << i;
      ASSERT_NEAR(g, ref[size_t(i)], 1e-6 * std::fabs(ref[size_t(i)]) + 1e-7)
          << "env " << e << " voxel " << i;
    }
  }
}

TEST_F(Cli, EsdfOfUint8BatchAndBoolGrid) {
  {
    const int n = 3, nz = 9, ny = 11, nx = 13;
    std::vector<uint8_t> occ = random_bytes(size_t(n * nz * ny * nx), 0.3, 1);
    // env 1 has no obstacle and reads the cap; uint8 values other than 1 count as occupied
    std::fill(occ.begin() + nz * ny * nx, occ.begin() + 2 * nz * ny * nx, uint8_t(0));
    std::vector<uint8_t> file_bytes = occ;
    for (size_t i = 0; i < file_bytes.size(); i += 7)
      if (file_bytes[i]) file_bytes[i] = 255;
    write_npy(in("batch.npy"), NpyDtype::kUint8, {n, nz, ny, nx}, file_bytes.data());
    expect_success(run({"esdf", "--occupancy", in("batch.npy"), "--resolution", "0.3", "--out",
                        out("batch_esdf.npy")}));
    const NpyArray got = read_npy(out("batch_esdf.npy"), "out");
    EXPECT_EQ(got.shape, (std::vector<int64_t>{n, nz, ny, nx}));
    expect_brute_force(got, occ, n, nx, ny, nz, double(0.3f));
  }
  {
    const int nz = 7, ny = 12, nx = 10;
    const std::vector<uint8_t> occ = random_bytes(size_t(nz * ny * nx), 0.1, 2);
    write_npy(in("grid.npy"), NpyDtype::kBool, {nz, ny, nx}, occ.data());
    expect_success(run({"esdf", "--occupancy", in("grid.npy"), "--resolution", "0.25", "--quiet",
                        "--out", out("grid_esdf.npy")}));
    const NpyArray got = read_npy(out("grid_esdf.npy"), "out");
    EXPECT_EQ(got.shape, (std::vector<int64_t>{nz, ny, nx}));
    expect_brute_force(got, occ, 1, nx, ny, nz, 0.25);
  }
  std::vector<std::string> names = entries("out");
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"batch_esdf.npy", "grid_esdf.npy"}));
}

TEST_F(Cli, HelpExitsZeroAndPrintsUsage) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"--help"}, {"worlds", "--help"}, {"esdf", "--help"}}) {
    const CliRun r = run(args);
    EXPECT_EQ(r.exit_code, 0) << r.command << "\nstderr: " << r.err;
    EXPECT_NE(r.out.find("Usage:"), std::string::npos) << r.command << "\n" << r.out;
    if (args.size() == 2) {
      EXPECT_NE(r.out.find(args[0]), std::string::npos) << r.out;
      EXPECT_NE(r.out.find("--out"), std::string::npos) << r.out;
    }
  }
  EXPECT_TRUE(entries("out").empty());
}

}  // namespace
}  // namespace aerobatch
