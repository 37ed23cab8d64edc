// aerobatch render end to end: every bad input exits 2 with exactly one line on stderr,
// "error: FIELD: got VALUE; allowed: ...", naming the flag, and leaves nothing in the output
// folder; the success paths write float32 (N, H, W) or (N, cams, H, W), the metadata beside it,
// one PNG per env named by world index, and agree across --first slices and explicit --poses.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "host/backend.h"
#include "host/npy.h"
#include "tests/support/cli_fixture.h"

namespace aerobatch {
namespace {

namespace fs = std::filesystem;
using testing::CliRun;
using testing::read_text;

class RenderCli : public testing::CliFixture {
 protected:
  // the project's failure contract, with the render command's stricter one-line form
  testing::CliRun expect_error(const std::vector<std::string>& args, const std::string& field,
                               bool expect_got = true) {
    const testing::CliRun r = expect_failure(args, field);
    SCOPED_TRACE(r.command);
    EXPECT_EQ(r.exit_code, 2);
    if (expect_got) {
      EXPECT_EQ(r.err.rfind("error: " + field + ": got ", 0), 0u) << r.err;
      EXPECT_NE(r.err.find("; allowed: "), std::string::npos) << r.err;
    }
    return r;
  }
};

std::vector<std::string> base_args(const std::string& out_path) {
  return {"render",   "--family", "forest", "--count", "2",     "--width", "16",
          "--height", "12",       "--hfov", "90",      "--out", out_path,  "--quiet"};
}

// `a` with each "--flag value" pair of `extra` replacing the flag's value there, or appended (so
// an error comes from the value, never from a repeated flag)
std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& extra) {
  for (size_t i = 0; i + 1 < extra.size(); i += 2) {
    bool replaced = false;
    for (size_t j = 1; j + 1 < a.size(); ++j)
      if (a[j] == extra[i]) {
        a[j + 1] = extra[i + 1];
        replaced = true;
        break;
      }
    if (!replaced) {
      a.push_back(extra[i]);
      a.push_back(extra[i + 1]);
    }
  }
  return a;
}

void write_poses(const std::string& path, const std::vector<float>& poses, int64_t rows) {
  write_npy(path, NpyDtype::kFloat32, {rows, 7}, poses.data());
}

std::vector<float> good_poses(int64_t rows) {
  std::vector<float> p;
  for (int64_t r = 0; r < rows; ++r) {
    const std::vector<float> row = {2.0f, 2.0f, 5.0f, 1.0f, 0.0f, 0.0f, 0.0f};
    p.insert(p.end(), row.begin(), row.end());
  }
  return p;
}

TEST_F(RenderCli, BadInputIsRefusedWithOneLineNamingTheFlag) {
  const std::string x = out("d.npy");
  const std::vector<std::string> base = base_args(x);
  // missing required flags
  expect_error({"render", "--width", "16", "--height", "12", "--hfov", "90", "--out", x},
               "--family", false);
  expect_error({"render", "--family", "forest", "--height", "12", "--hfov", "90", "--out", x},
               "--width", false);
  expect_error({"render", "--family", "forest", "--width", "16", "--hfov", "90", "--out", x},
               "--height", false);
  expect_error({"render", "--family", "forest", "--width", "16", "--height", "12", "--out", x},
               "--hfov", false);
  expect_error({"render", "--family", "forest", "--width", "16", "--height", "12", "--hfov", "90"},
               "--out", false);
  for (const char* w : {"0", "-1", "abc", "16385", "2.5", ""})
    expect_error(with(base, {"--width", w}), "--width");
  for (const char* h : {"0", "-3", "x", "99999", "1e2"})
    expect_error(with(base, {"--height", h}), "--height");
  for (const char* f : {"0", "180", "-5", "200", "nan", "inf", "abc", "", "90deg", " 90", "90 "})
    expect_error(with(base, {"--hfov", f}), "--hfov");
  for (const char* m : {"0", "-1", "nan", "inf", "abc"})
    expect_error(with(base, {"--max-range", m}), "--max-range");
  expect_error(with(base, {"--min-range", "-1"}), "--min-range");
  expect_error(with(base, {"--min-range", "5", "--max-range", "5"}), "--max-range");
  expect_error(with(base, {"--measure", "distance"}), "--measure");
  for (const char* c : {"", "0,,90", "abc", "0,1,2,3,4,5,6,7,8", "400"})
    expect_error(with(base, {"--cameras", c}), "--cameras");
  expect_error(with(base, {"--dropout", "1.5"}), "--dropout");
  expect_error(with(base, {"--noise-sigma", "-0.1"}), "--noise-sigma");
  expect_error(with(base, {"--noise-growth", "nan"}), "--noise-growth");
  expect_error(with(base, {"--quantisation", "-1"}), "--quantisation");
  expect_error(with(base, {"--noise-seed", "-1"}), "--noise-seed");
  expect_error(with(base, {"--frame", "4294967296"}), "--frame");
  // the world flags, as worlds checks them
  expect_error(with(base, {"--count", "0"}), "--count");
  expect_error(with(base, {"--dims", "80,80"}), "--dims");
  expect_error(with(base, {"--resolution", "0"}), "--resolution");
  expect_error(with(base, {"--param", "nope=1"}), "--param");
  expect_error(with(base, {"--param", "spacing=-3"}), "--param spacing");
  expect_error(with(base, {"--bogus", "1"}), "--bogus", false);
  expect_error(with(base, {"--backend", "gpu"}), "--backend");
  expect_error(with(base, {"--march", "coarse"}), "--march");
  if (cuda_available()) {
    expect_error(with(base, {"--march", "bounded", "--fast", "float"}), "--march");
    expect_error(with(base, {"--march", "cell-slope", "--fast", "half"}), "--march");
  }
  if (!cuda_available()) expect_error(with(base, {"--backend", "cuda"}), "--backend");
  expect_error(
      {"render", "--family", "tree", "--width", "16", "--height", "12", "--hfov", "90", "--out", x},
      "--family");
  // outputs
  expect_error(with(base_args(out("missing/d.npy")), {}), "--out");
  expect_error(with(base_args(out("d.json")), {}), "--out");
  expect_error(with(base, {"--png", out("missing/img")}), "--png");
  // an image batch that cannot fit in memory
  expect_error(with(base, {"--count", "1000000000", "--width", "4096", "--height", "4096"}),
               "--count");
}

TEST_F(RenderCli, BadPosesFilesAreRefusedNamingPoses) {
  const std::string x = out("d.npy");
  const std::vector<std::string> base = base_args(x);
  const auto poses = [&](const std::string& file) { return with(base, {"--poses", file}); };
  expect_error(poses(in("missing.npy")), "--poses");
  { std::ofstream(in("text.npy")) << "not a numpy file\n"; }
  expect_error(poses(in("text.npy")), "--poses");
  std::vector<double> as_double(14, 0.0);
  as_double[3] = as_double[10] = 1.0;
  write_npy(in("f64.npy"), NpyDtype::kFloat64, {2, 7}, as_double.data());
  expect_error(poses(in("f64.npy")), "--poses");
  std::vector<int32_t> as_int(14, 0);
  write_npy(in("i32.npy"), NpyDtype::kInt32, {2, 7}, as_int.data());
  expect_error(poses(in("i32.npy")), "--poses");
  write_npy(in("cols6.npy"), NpyDtype::kFloat32, {2, 6}, good_poses(2).data());
  expect_error(poses(in("cols6.npy")), "--poses");
  write_poses(in("rows3.npy"), good_poses(3), 3);  // --count is 2
  expect_error(poses(in("rows3.npy")), "--poses");
  write_npy(in("rank1.npy"), NpyDtype::kFloat32, {7}, good_poses(1).data());
  expect_error(poses(in("rank1.npy")), "--poses");
  write_npy(in("rank3.npy"), NpyDtype::kFloat32, {2, 1, 7}, good_poses(2).data());
  expect_error(poses(in("rank3.npy")), "--poses");
  for (const float bad :
       {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    std::vector<float> p = good_poses(2);
    p[7 + 1] = bad;
    write_poses(in("nonfinite.npy"), p, 2);
    expect_error(poses(in("nonfinite.npy")), "--poses");
  }
  for (const float qw : {1.01f, 0.99f, 0.0f}) {
    std::vector<float> p = good_poses(2);
    p[7 + 3] = qw;  // row 1: |q| = qw
    write_poses(in("unnormalised.npy"), p, 2);
    expect_error(poses(in("unnormalised.npy")), "--poses");
  }
  // within 1e-3 of unit is accepted
  std::vector<float> p = good_poses(2);
  p[3] = 1.0009f;
  write_poses(in("nearly.npy"), p, 2);
  const CliRun ok = run(poses(in("nearly.npy")));
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
}

NpyArray read_out(const std::string& path) { return read_npy(path, "test"); }

std::vector<float> floats(const NpyArray& a) {
  std::vector<float> v(a.data.size() / 4);
  std::memcpy(v.data(), a.data.data(), a.data.size());
  return v;
}

// The (3, 24, 32) float32 depth of 3 forest worlds at 15 m range: finite, 0 or in (0, 15] m,
// more than half the pixels valid.
void expect_forest_depth(const NpyArray& a) {
  EXPECT_EQ(a.dtype, NpyDtype::kFloat32);
  EXPECT_EQ(a.shape, (std::vector<int64_t>{3, 24, 32}));
  int64_t valid = 0;
  for (float d : floats(a)) {
    ASSERT_TRUE(std::isfinite(d));
    ASSERT_TRUE(d == 0.0f || (d > 0.0f && d <= 15.0f)) << d;
    valid += d > 0.0f;
  }
  EXPECT_GT(valid, 3 * 24 * 32 / 2);
}

TEST_F(RenderCli, WritesDepthMetadataAndImages) {
  const std::string x = out("d.npy");
  const CliRun r =
      run({"render", "--family", "forest", "--count", "3", "--width", "32", "--height", "24",
           "--hfov", "90", "--max-range", "15", "--png", out("img"), "--out", x});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("rendered 3 forest worlds"), std::string::npos) << r.out;
  expect_forest_depth(read_out(x));
  const nlohmann::json doc = nlohmann::json::parse(read_text(out("d.json")));
  EXPECT_EQ(doc["format"], "aerobatch.depth/1");
  EXPECT_EQ(doc["no_return_value"], 0.0);
  EXPECT_EQ(doc["shape"], nlohmann::json::array({3, 24, 32}));
  EXPECT_EQ(doc["envs"].size(), 3u);
  EXPECT_FLOAT_EQ(doc["intrinsics"]["fx"].get<float>(), 16.0f);
  for (int e = 0; e < 3; ++e) {
    char name[32];
    std::snprintf(name, sizeof name, "img_%06d.png", e);
    const std::string png = read_text(out(name));
    ASSERT_GT(png.size(), 33u) << name;
    EXPECT_EQ(png.substr(1, 3), "PNG");
    // IHDR width and height, big-endian, right after the signature and chunk header
    const auto be32 = [&](size_t at) {
      return (uint32_t(uint8_t(png[at])) << 24) | (uint32_t(uint8_t(png[at + 1])) << 16) |
             (uint32_t(uint8_t(png[at + 2])) << 8) | uint32_t(uint8_t(png[at + 3]));
    };
    EXPECT_EQ(be32(16), 32u);
    EXPECT_EQ(be32(20), 24u);
  }
  for (const auto& e : fs::directory_iterator(root_ / "out"))
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
}

TEST_F(RenderCli, SeveralCamerasFirstSlicesAndExplicitPosesAgree) {
  const std::vector<std::string> common = {"render", "--family", "forest", "--seed",
                                           "4",      "--width",  "20",     "--height",
                                           "10",     "--hfov",   "100",    "--quiet"};
  // two cameras: (N, cams, H, W), camera 0 equal to the single-camera render
  ASSERT_EQ(run(with(common, {"--count", "3", "--out", out("one.npy")})).exit_code, 0);
  const CliRun rig = run(with(common, {"--count", "3", "--cameras", "0,180", "--png", out("rig"),
                                       "--out", out("rig.npy")}));
  ASSERT_EQ(rig.exit_code, 0) << rig.err;
  const NpyArray one = read_out(out("one.npy")), two = read_out(out("rig.npy"));
  EXPECT_EQ(two.shape, (std::vector<int64_t>{3, 2, 10, 20}));
  const std::vector<float> f1 = floats(one), f2 = floats(two);
  for (int e = 0; e < 3; ++e)
    EXPECT_EQ(std::memcmp(f1.data() + e * 200, f2.data() + e * 400, 200 * 4), 0) << e;
  const std::string png = read_text(out("rig_000000.png"));
  ASSERT_GT(png.size(), 24u);
  EXPECT_EQ(uint8_t(png[19]), 40u);  // cameras side by side: 2 x 20 wide
  // --first 1 --count 1 is env 1 of the batch, bit for bit, and its PNG is named by world index
  ASSERT_EQ(run(with(common, {"--count", "1", "--first", "1", "--png", out("w"), "--out",
                              out("first.npy")}))
                .exit_code,
            0);
  EXPECT_TRUE(fs::exists(out("w_000001.png")));
  const std::vector<float> f_first = floats(read_out(out("first.npy")));
  EXPECT_EQ(std::memcmp(f_first.data(), f1.data() + 200, 200 * 4), 0);
  // --march bounded and cell-slope: the same images to within the refinement's bracket, and the
  // mode recorded. A hit on the crossing moves within its last bracket; an exact march's threshold
  // hit, grazing a surface without crossing it, is passed by the bounded march's solve or the
  // slope's longer stride, which may then hit a surface farther on: tests/test_render.cpp holds
  // every march to the interpolant.
  for (const std::string march : {"bounded", "cell-slope"}) {
    SCOPED_TRACE(march);
    ASSERT_EQ(run(with(common, {"--count", "3", "--march", march, "--out", out(march + ".npy")}))
                  .exit_code,
              0);
    const std::vector<float> f = floats(read_out(out(march + ".npy")));
    ASSERT_EQ(f.size(), f1.size());
    int64_t both = 0, close = 0;
    for (size_t i = 0; i < f1.size(); ++i) {
      if (f1[i] == 0.0f || f[i] == 0.0f) continue;  // a no-return status may differ
      ++both;
      close += std::fabs(f[i] - f1[i]) < 1e-4f;
    }
    EXPECT_GT(both, int64_t(f1.size() / 2));
    EXPECT_GE(close, both * 95 / 100);
    const nlohmann::json doc = nlohmann::json::parse(read_text(out(march + ".json")));
    EXPECT_EQ(doc["depth_mode"], march);
    if (march != "bounded") continue;
    EXPECT_EQ(doc["bounded_march"]["bound_quantum_voxels"], 0.0625);
    EXPECT_EQ(doc["bounded_march"]["solve_surface_cells"], true);
  }
  // the default poses, given back explicitly, render the same images
  const nlohmann::json doc = nlohmann::json::parse(read_text(out("one.json")));
  std::vector<float> poses;
  for (const auto& env : doc["envs"])
    for (const auto& v : env["pose_world_body"]) poses.push_back(v.get<float>());
  write_poses(in("poses.npy"), poses, 3);
  const CliRun given =
      run(with(common, {"--count", "3", "--poses", in("poses.npy"), "--out", out("given.npy")}));
  ASSERT_EQ(given.exit_code, 0) << given.err;
  const std::vector<float> f_given = floats(read_out(out("given.npy")));
  EXPECT_EQ(std::memcmp(f_given.data(), f1.data(), f1.size() * 4), 0);
  // noise flags change the image and are reproducible
  const std::vector<std::string> noisy = {"--count",   "3",   "--noise-sigma", "0.05",
                                          "--dropout", "0.1", "--noise-seed",  "5"};
  ASSERT_EQ(run(with(with(common, noisy), {"--out", out("n1.npy")})).exit_code, 0);
  ASSERT_EQ(run(with(with(common, noisy), {"--out", out("n2.npy")})).exit_code, 0);
  const std::vector<float> n1 = floats(read_out(out("n1.npy"))),
                           n2 = floats(read_out(out("n2.npy")));
  EXPECT_EQ(std::memcmp(n1.data(), n2.data(), n1.size() * 4), 0);
  EXPECT_NE(std::memcmp(n1.data(), f1.data(), n1.size() * 4), 0);
}

TEST_F(RenderCli, FastModeIsRefusedUnknownOrWithoutTheCudaBackend) {
  const std::string x = out("d.npy");
  const std::vector<std::string> base = base_args(x);
  // an unknown mode, on any backend
  for (const char* m : {"fp16", "", "on", "OFF", "half,float"})
    for (const char* b : {"cpu", "auto"}) {
      const CliRun r = expect_error(with(base, {"--backend", b, "--fast", m}), "--fast");
      EXPECT_EQ(r.err,
                std::string("error: --fast: got '") + m + "'; allowed: off, float or half\n");
    }
  // float or half with a backend that is not cuda: --backend cpu, or auto where it means cpu
  std::vector<std::string> backends = {"cpu"};
  if (!cuda_available()) backends.push_back("auto");
  for (const std::string& b : backends)
    for (const char* m : {"half", "float"}) {
      const std::vector<std::string> args = with(base, {"--backend", b, "--fast", m});
      const CliRun r = run(args);
      SCOPED_TRACE(r.command);
      EXPECT_NE(r.exit_code, 0);
      EXPECT_NE(r.err.find("--fast"), std::string::npos) << r.err;
      EXPECT_FALSE(fs::exists(x));
      EXPECT_FALSE(fs::exists(out("d.json")));
      // and the whole contract: exit 2, one line, nothing (no temporary either) in out/
      const CliRun again = expect_error(args, "--fast");
      EXPECT_NE(again.err.find("the fast mode needs the cuda backend"), std::string::npos)
          << again.err;
    }
  // refused before any output is touched, --png included
  expect_error(with(base, {"--backend", "cpu", "--fast", "half", "--png", out("img")}), "--fast");
  // the help says what it is
  const CliRun help = run({"render", "--help"});
  EXPECT_EQ(help.exit_code, 0) << help.err;
  EXPECT_NE(help.out.find("--fast"), std::string::npos) << help.out;
  EXPECT_NE(help.out.find("CUDA only"), std::string::npos) << help.out;
  EXPECT_NE(help.out.find("bench/RESULTS.md"), std::string::npos) << help.out;
}

TEST_F(RenderCli, FastOffIsTheDefaultExactMode) {
  const std::vector<std::string> common = {
      "render", "--family", "forest", "--count", "3",  "--seed",    "2",     "--width",
      "24",     "--height", "16",     "--hfov",  "90", "--cameras", "0,120", "--quiet"};
  ASSERT_EQ(run(with(common, {"--out", out("plain.npy")})).exit_code, 0);
  const CliRun off = run(with(common, {"--fast", "off", "--out", out("off.npy")}));
  ASSERT_EQ(off.exit_code, 0) << off.err;
  const std::string plain = read_text(out("plain.npy"));
  ASSERT_GT(plain.size(), 3u * 2 * 16 * 24 * 4);
  EXPECT_TRUE(plain == read_text(out("off.npy")));
  EXPECT_EQ(read_text(out("plain.json")), read_text(out("off.json")));
  const nlohmann::json doc = nlohmann::json::parse(read_text(out("off.json")));
  EXPECT_EQ(doc["depth_mode"], "exact");
}

TEST_F(RenderCli, FastModeRendersOnTheCudaBackend) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
  for (const std::string m : {"half", "float"}) {
    SCOPED_TRACE(m);
    const std::string x = out("fast_" + m + ".npy");
    const CliRun r =
        run({"render", "--family", "forest", "--count", "3", "--width", "32", "--height", "24",
             "--hfov", "90", "--max-range", "15", "--backend", "cuda", "--fast", m, "--out", x});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("fast-" + m), std::string::npos) << r.out;
    expect_forest_depth(read_out(x));
    const nlohmann::json doc = nlohmann::json::parse(read_text(out("fast_" + m + ".json")));
    EXPECT_EQ(doc["depth_mode"], "fast-" + m);
    EXPECT_EQ(doc["shape"], nlohmann::json::array({3, 24, 32}));
  }
}

}  // namespace
}  // namespace aerobatch
