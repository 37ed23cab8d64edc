// aerobatch worlds, render and track under mpirun (CPU backend): R = 2 and 3 (uneven ranges, and
// more ranks than envs) write the bytes one process writes; a rank that fails or is killed is
// reported with its rank and env range, what the others computed is kept as a partial output, and
// --resume (with any number of ranks, or none) completes it into the single process's files.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "host/backend.h"
#include "host/npy.h"
#include "tests/support/mpi_fixture.h"

namespace aerobatch {
namespace {

class BatchMpi : public testing::MpiCliFixture {
 protected:
  // One process writes out/one.*, then R = 2 and 3 (and 7: ranks without envs) write out/rR.*;
  // each file of `suffixes` must be byte for byte the single process's.
  void expect_same_files(const std::vector<std::string>& args_before_out,
                         const std::vector<std::string>& suffixes, const std::string& ext,
                         const std::vector<int>& rank_counts = {2, 3}) {
    std::vector<std::string> one = args_before_out;
    one.insert(one.end(), {"--quiet", "--out", out("one" + ext)});
    const testing::CliRun r1 = run(one);
    ASSERT_EQ(r1.exit_code, 0) << r1.command << "\n" << r1.err;
    for (int ranks : rank_counts) {
      const std::string name = "r" + std::to_string(ranks);
      std::vector<std::string> many = args_before_out;
      many.insert(many.end(), {"--quiet", "--out", out(name + ext)});
      const testing::CliRun r = mpirun(ranks, many);
      ASSERT_EQ(r.exit_code, 0) << r.command << "\n" << r.err;
      for (const std::string& s : suffixes) {
        const std::string a = testing::read_text(out("one" + s)),
                          b = testing::read_text(out(name + s));
        EXPECT_FALSE(a.empty()) << s;
        EXPECT_TRUE(a == b) << name << s << " differs from one process's";
      }
    }
  }

  std::vector<std::string> sorted(std::vector<std::string> v) const {
    std::sort(v.begin(), v.end());
    return v;
  }
  bool exists(const std::string& path) const { return std::filesystem::exists(path); }
  void reset_out() const {
    for (const std::string& name : entries("out")) std::filesystem::remove_all(out(name));
  }

  // The single process's files for `args` (+ --quiet --out out/NAME`ext`), for comparing.
  void run_one(const std::vector<std::string>& args, const std::string& name,
               const std::string& ext) {
    std::vector<std::string> full = args;
    full.insert(full.end(), {"--quiet", "--out", out(name + ext)});
    const testing::CliRun r = run(full);
    ASSERT_EQ(r.exit_code, 0) << r.command << "\n" << r.err;
  }

  // The outputs named out/NAME + each of `suffixes` equal out/REF's, byte for byte.
  void expect_same_as(const std::string& name, const std::string& ref,
                      const std::vector<std::string>& suffixes) {
    for (const std::string& s : suffixes) {
      const std::string a = testing::read_text(out(ref + s)), b = testing::read_text(out(name + s));
      EXPECT_FALSE(a.empty()) << ref << s;
      EXPECT_TRUE(a == b) << name << s << " differs from " << ref << s;
    }
  }

  // A failing rank: exit 1, one "error:" line naming the rank and its range, the other ranks'
  // envs kept in out/f`ext`.partial (nothing else in out/); --resume on `resume_ranks` ranks (1:
  // one process) then writes the single process's files and removes the partial output.
  void expect_rank_failure(int ranks, const std::vector<std::string>& args, int failing,
                           const std::string& range, const std::vector<std::string>& suffixes,
                           const std::string& ext, int resume_ranks) {
    run_one(args, "one", ext);
    std::vector<std::string> full = args;
    full.insert(full.end(), {"--quiet", "--out", out("f" + ext)});
    const testing::CliRun r =
        mpirun(ranks, full, "AEROBATCH_TEST_FAIL_RANK=" + std::to_string(failing));
    SCOPED_TRACE(r.command);
    EXPECT_EQ(r.exit_code, 1) << r.err;
    const std::string want = "error: rank " + std::to_string(failing) + " failed on " + range;
    EXPECT_EQ(r.err.rfind(want, 0), 0u) << r.err;
    EXPECT_NE(r.err.find("--resume"), std::string::npos) << r.err;
    std::vector<std::string> want_out = {"f" + ext + ".partial", "f" + ext + ".partial.jsonl"};
    for (const std::string& suffix : suffixes) want_out.push_back("one" + suffix);
    EXPECT_EQ(sorted(entries("out")), sorted(want_out)) << "out/ holds other files";
    // without --resume the partial output is refused, and left as it is
    const testing::CliRun again = mpirun(ranks, full);
    EXPECT_EQ(again.exit_code, 2) << again.err;
    EXPECT_EQ(again.err.rfind("error: --out", 0), 0u) << again.err;
    EXPECT_NE(again.err.find("--resume"), std::string::npos) << again.err;
    full.push_back("--resume");
    const testing::CliRun resumed = resume_ranks == 1 ? run(full) : mpirun(resume_ranks, full);
    ASSERT_EQ(resumed.exit_code, 0) << resumed.command << "\n" << resumed.err;
    expect_same_as("f", "one", suffixes);
    EXPECT_FALSE(exists(out("f" + ext + ".partial")));
    EXPECT_FALSE(exists(out("f" + ext + ".partial.jsonl")));
  }
};

const std::vector<std::string> kWorlds = {"worlds",   "--family",  "forest",  "--count", "5",
                                          "--seed",   "3",         "--first", "2",       "--dims",
                                          "40,32,12", "--backend", "cpu"};

std::vector<std::string> render_args() {
  return {"render", "--family",       "forest", "--count",        "5",        "--seed",
          "3",      "--first",        "1",      "--dims",         "40,32,12", "--width",
          "24",     "--height",       "16",     "--hfov",         "90",       "--cameras",
          "0,90",   "--noise-sigma",  "0.05",   "--noise-growth", "0.01",     "--dropout",
          "0.1",    "--quantisation", "0.01",   "--noise-seed",   "7",        "--frame",
          "2",      "--backend",      "cpu"};
}

TEST_F(BatchMpi, WorldsAreTheSingleProcessFiles) {
  expect_same_files(kWorlds, {".npy", ".json"}, ".npy", {2, 3, 7});
}

std::vector<std::string> on_cuda(std::vector<std::string> args) {
  for (size_t i = 0; i + 1 < args.size(); ++i)
    if (args[i] == "--backend") args[i + 1] = "cuda";
  return args;
}

// On the cuda backend each rank takes a GPU of its machine (local rank mod device count; ranks
// share one where there are more ranks than GPUs): the files are still the single process's, and
// its tensors are the CPU backend's bytes.
TEST_F(BatchMpi, CudaRanksWriteTheSingleProcessFiles) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA backend or device";
  for (const std::vector<std::string>& cpu : {kWorlds, render_args()}) {
    SCOPED_TRACE(cpu[0]);
    expect_same_files(on_cuda(cpu), {".npy", ".json"}, ".npy", {2, 3});
    std::vector<std::string> ref = cpu;
    ref.insert(ref.end(), {"--quiet", "--out", out("cpu.npy")});
    ASSERT_EQ(run(ref).exit_code, 0);
    EXPECT_TRUE(testing::read_text(out("cpu.npy")) == testing::read_text(out("r3.npy")))
        << "the cuda ranks' tensor differs from the CPU backend's";
  }
}

TEST_F(BatchMpi, RenderWithNoiseAndPngsIsTheSingleProcessFiles) {
  std::vector<std::string> args = render_args();
  expect_same_files(args, {".npy", ".json"}, ".npy");
  // PNGs too (named by world index, written by rank 0 as the ranges arrive)
  std::vector<std::string> one = args, many = args;
  one.insert(one.end(), {"--quiet", "--png", out("one_png"), "--out", out("onep.npy")});
  many.insert(many.end(), {"--quiet", "--png", out("r3_png"), "--out", out("r3p.npy")});
  ASSERT_EQ(run(one).exit_code, 0);
  ASSERT_EQ(mpirun(3, many).exit_code, 0);
  for (int w = 1; w <= 5; ++w) {
    char suffix[32];
    std::snprintf(suffix, sizeof suffix, "_%06d.png", w);
    const std::string a = testing::read_text(out(std::string("one_png") + suffix));
    EXPECT_FALSE(a.empty());
    EXPECT_TRUE(a == testing::read_text(out(std::string("r3_png") + suffix))) << suffix;
  }
}

TEST_F(BatchMpi, RenderWithPosesIsTheSingleProcessFiles) {
  std::vector<float> poses;
  for (int e = 0; e < 5; ++e) {
    const std::vector<float> row = {2.0f + float(e), 3.0f, 4.0f, 1.0f, 0.0f, 0.0f, 0.0f};
    poses.insert(poses.end(), row.begin(), row.end());
  }
  write_npy(in("poses.npy"), NpyDtype::kFloat32, {5, 7}, poses.data());
  std::vector<std::string> args = render_args();
  args.insert(args.end(), {"--poses", in("poses.npy")});
  expect_same_files(args, {".npy", ".json"}, ".npy");
}

const std::vector<std::string> kTrack = {
    "track", "--vehicle", "crazyflie", "--trajectory", "figure8", "--duration", "0.5", "--dt",
    "0.005", "--count",   "5",         "--seed",       "4",       "--backend",  "cpu"};

TEST_F(BatchMpi, TrackIsTheSingleProcessLog) {
  expect_same_files(kTrack, {".json"}, ".json", {2, 3, 7});
}

TEST_F(BatchMpi, TrackWithOneTrajectoryPerEnvIsTheSingleProcessLog) {
  {
    std::ofstream f(in("traj.json"));
    f << R"({"trajectories": [{"waypoints": [[0,0,1],[1,0,1],[1,1,1.5]]},
        {"waypoints": [[0,0,1],[0,1,1]]}, {"waypoints": [[0,0,1],[-1,0,1],[0,0,2]]},
        {"waypoints": [[0,0,1],[0.5,0.5,1]]}]})";
  }
  expect_same_files({"track", "--vehicle", "crazyflie", "--trajectory", in("traj.json"),
                     "--duration", "0.3", "--dt", "0.005", "--seed", "4", "--backend", "cpu"},
                    {".json"}, ".json");
}

TEST_F(BatchMpi, AFailingRankLeavesTheOthersEnvsAndResumeCompletesThem) {
  {
    SCOPED_TRACE("track");
    expect_rank_failure(3, kTrack, 2, "envs 4..4 of 5", {".json"}, ".json", 2);
  }
  reset_out();
  {
    SCOPED_TRACE("worlds, rank 1");
    expect_rank_failure(3, kWorlds, 1, "envs 2..3 of 5", {".npy", ".json"}, ".npy", 1);
  }
  reset_out();
  {
    SCOPED_TRACE("render");
    expect_rank_failure(2, render_args(), 1, "envs 3..4 of 5", {".npy", ".json"}, ".npy", 3);
  }
  reset_out();
  {
    SCOPED_TRACE("worlds, rank 0");
    expect_rank_failure(2, kWorlds, 0, "envs 0..2 of 5", {".npy", ".json"}, ".npy", 2);
  }
}

// A rank that dies (here: exits before its second chunk) makes mpirun end the job. Each round of
// chunks ends with rank 0's go-ahead, sent once it has stored them, so every chunk of the rounds
// before is kept; a line cut short at the end of the log is dropped; --resume completes the rest.
TEST_F(BatchMpi, AKilledRankKeepsTheFinishedChunksAndResumeCompletesThem) {
  struct Case {
    std::vector<std::string> args;
    std::string ext;
    std::vector<std::string> suffixes;
    size_t seed_at;  // the --seed value's index in args
  };
  std::vector<std::string> worlds = kWorlds, track = kTrack;
  worlds[4] = "12";  // 12 envs on 3 ranks: 4 each, in chunks of one
  track[10] = "12";
  for (const Case& c :
       {Case{worlds, ".npy", {".npy", ".json"}, 6}, Case{track, ".json", {".json"}, 12}}) {
    SCOPED_TRACE(c.args[0]);
    reset_out();
    run_one(c.args, "one", c.ext);
    std::vector<std::string> full = c.args;
    full.insert(full.end(), {"--quiet", "--out", out("k" + c.ext)});
    const testing::CliRun killed =
        mpirun(3, full, "AEROBATCH_TEST_FAIL_RANK=2 AEROBATCH_TEST_FAIL_HARD=1");
    EXPECT_NE(killed.exit_code, 0);
    EXPECT_FALSE(exists(out("k" + c.ext)));
    const std::string log = out("k" + c.ext + ".partial.jsonl");
    const std::string text = testing::read_text(log);
    const int64_t lines = std::count(text.begin(), text.end(), '\n');
    EXPECT_GE(lines, 1 + 3) << "the manifest and round 0 of every rank:\n" << text;
    EXPECT_LT(lines, 1 + 12) << text;
    {
      std::ofstream cut(log, std::ios::app);
      cut << R"({"count":1,"first":11,"me)";  // as a write killed part way would leave it
    }
    // another command's inputs are refused, and the partial output stays
    std::vector<std::string> other = full;
    other[c.seed_at] = "5";
    other.push_back("--resume");
    const testing::CliRun refused = run(other);
    EXPECT_EQ(refused.exit_code, 2) << refused.err;
    EXPECT_EQ(refused.err.rfind("error: --resume", 0), 0u) << refused.err;
    EXPECT_NE(refused.err.find("--seed=" + c.args[c.seed_at]), std::string::npos) << refused.err;
    full.push_back("--resume");
    const testing::CliRun resumed = mpirun(2, full);
    ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
    expect_same_as("k", "one", c.suffixes);
    EXPECT_FALSE(exists(log));
  }
}

// When no chunk was stored (the one rank with envs failed), nothing exists to resume: the error
// says so and out/ stays empty.
TEST_F(BatchMpi, AFailureBeforeAnyChunkWritesNothing) {
  std::vector<std::string> args = kWorlds;
  args[4] = "1";  // one env: rank 0's; rank 1 holds none
  args.insert(args.end(), {"--quiet", "--out", out("n.npy")});
  const testing::CliRun r = mpirun(2, args, "AEROBATCH_TEST_FAIL_RANK=0");
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(r.err.rfind("error: rank 0 failed on envs 0..0 of 1", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("nothing was written"), std::string::npos) << r.err;
  EXPECT_TRUE(entries("out").empty()) << "out/ is not empty";
}

// A partial output that is not intact (its tensor cut short, or its log gone) is refused by
// --resume with one error naming it, and left as it is; nothing else is written.
TEST_F(BatchMpi, ResumeRefusesADamagedPartialOutput) {
  std::vector<std::string> full = kWorlds;
  full.insert(full.end(), {"--quiet", "--out", out("d.npy")});
  const testing::CliRun failed = mpirun(3, full, "AEROBATCH_TEST_FAIL_RANK=1");
  ASSERT_EQ(failed.exit_code, 1) << failed.err;
  const std::string data = out("d.npy.partial"), log = out("d.npy.partial.jsonl");
  ASSERT_TRUE(exists(data) && exists(log));
  full.push_back("--resume");
  const auto expect_refused = [&](const std::string& what) {
    SCOPED_TRACE(what);
    const testing::CliRun r = run(full);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(r.err.rfind("error: --resume", 0), 0u) << r.err;
    EXPECT_NE(r.err.find("intact partial output"), std::string::npos) << r.err;
    EXPECT_FALSE(exists(out("d.npy")));
    EXPECT_FALSE(exists(out("d.json")));
  };
  const uint64_t size = std::filesystem::file_size(data);
  std::filesystem::copy_file(data, in("d.partial.copy"));
  std::filesystem::resize_file(data, size - 4);
  expect_refused("the tensor cut short");
  EXPECT_EQ(std::filesystem::file_size(data), size - 4);
  std::filesystem::copy_file(in("d.partial.copy"), data,
                             std::filesystem::copy_options::overwrite_existing);
  const std::string kept = testing::read_text(log);
  std::filesystem::remove(log);
  expect_refused("the log gone");
  {
    std::ofstream f(log);
    f << kept;
  }
  const testing::CliRun resumed = run(full);  // restored: it completes
  EXPECT_EQ(resumed.exit_code, 0) << resumed.err;
  run_one(kWorlds, "one", ".npy");
  expect_same_as("d", "one", {".npy", ".json"});
}

TEST_F(BatchMpi, BadInputIsRankZerosOneError) {
  std::vector<std::string> args = kWorlds;
  args.insert(args.end(), {"--resolution", "-1", "--out", out("b.npy")});
  const testing::CliRun r = mpirun(2, args);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(r.err.rfind("error: --resolution", 0), 0u) << r.err;
  EXPECT_EQ(r.err.find("error:", 1), std::string::npos) << "more than one rank reported: " << r.err;
  EXPECT_TRUE(entries("out").empty());
}

}  // namespace
}  // namespace aerobatch
