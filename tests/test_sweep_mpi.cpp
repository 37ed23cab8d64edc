// aerobatch sweep under mpirun (CPU backend): R = 2 and 3 (uneven shares) write the files one
// process writes, the same but for the timing fields; a rank that fails is reported, the other
// ranks' runs are kept, and --resume completes the sweep with the same results.
#include <gtest/gtest.h>

#include <cstdlib>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "host/backend.h"
#include "tests/support/mpi_fixture.h"

namespace aerobatch {
namespace {

class SweepMpi : public testing::MpiCliFixture {
 protected:
  std::vector<std::string> sweep(const std::string& dir) const {
    return {"sweep",
            "--maps",
            "empty,window,forest:2",
            "--planners",
            "rrt,rrtstar",
            "--seeds",
            "0:5",
            "--iters",
            "200",
            "--backend",
            "cpu",
            "--quiet",
            "--out",
            dir};
  }
};

// runs.jsonl without its timing field, line by line
std::vector<nlohmann::json> runs_without_timing(const std::string& path) {
  std::vector<nlohmann::json> out;
  std::istringstream in(testing::read_text(path));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    nlohmann::json j = nlohmann::json::parse(line);
    j.erase("plan_ms");
    out.push_back(j);
  }
  return out;
}

std::map<std::string, nlohmann::json> by_key(const std::vector<nlohmann::json>& runs) {
  std::map<std::string, nlohmann::json> out;
  for (const nlohmann::json& j : runs)
    out[j["map"].get<std::string>() + "/" + j["planner"].get<std::string>() + "/" +
        std::to_string(j.value("world", uint64_t(0))) + "/" +
        std::to_string(j["seed"].get<uint64_t>())] = j;
  return out;
}

nlohmann::json summary_without_timing(const std::string& path, bool drop_planned_now = false) {
  nlohmann::json s = nlohmann::json::parse(testing::read_text(path));
  s.erase("planning_ms_now");
  s.erase("host_ms_now");
  s.erase("threads");
  if (drop_planned_now) s.erase("planned_now");
  for (nlohmann::json& c : s["cells"]) c.erase("plan_ms_mean");
  return s;
}

std::vector<std::string> split_keep(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

// An OMPL log with its timing fields blanked: "Starting at", the CPU info block, the seconds
// lines, the "time REAL" column of the runs and the time of each progress sample.
std::string ompl_without_timing(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> lines;
  std::string l;
  while (std::getline(in, l)) lines.push_back(l);
  std::string out;
  int blocks = 0;
  for (size_t i = 0; i < lines.size(); ++i) {
    std::string line = lines[i];
    auto ends = [&](const std::string& suffix) {
      return line.size() >= suffix.size() &&
             line.compare(line.size() - suffix.size(), suffix.size(), suffix) == 0;
    };
    if (line.rfind("Starting at ", 0) == 0 || ends(" seconds per run") ||
        ends(" seconds spent to collect the data")) {
      out += "<timing>\n";
      continue;
    }
    if (line == "<<<|" && ++blocks == 2) {  // the CPU info block (threads per process)
      while (i < lines.size() && lines[i] != "|>>>") ++i;
      out += "<cpu info>\n";
      continue;
    }
    const bool runs =
        ends(" properties for each run") && line.find("progress") == std::string::npos;
    const bool progress = ends(" progress properties for each run");
    out += line + "\n";
    if (!runs && !progress) continue;
    const int64_t n = std::stoll(line);
    int64_t time_col = -1;
    for (int64_t k = 0; k < n; ++k) {
      out += lines[++i] + "\n";
      if (lines[i] == "time REAL") time_col = k;
    }
    const int64_t n_runs = std::stoll(lines[++i]);
    out += lines[i] + "\n";
    for (int64_t r = 0; r < n_runs; ++r) {
      const std::string& row = lines[++i];
      if (runs) {
        std::vector<std::string> v = split_keep(row, ';');
        if (time_col >= 0) v[size_t(time_col)] = "<t>";
        for (const std::string& x : v) out += x + "|";
      } else {
        for (const std::string& sample : split_keep(row, ';')) {
          std::vector<std::string> v = split_keep(sample, ',');
          if (time_col >= 0 && v.size() > size_t(time_col)) v[size_t(time_col)] = "<t>";
          for (const std::string& x : v) out += x + ",";
          out += ";";
        }
      }
      out += "\n";
    }
  }
  return out;
}

TEST_F(SweepMpi, RanksWriteWhatOneProcessWrites) {
  const testing::CliRun one = run(sweep(out("one")));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const std::vector<nlohmann::json> ref = runs_without_timing(out("one") + "/runs.jsonl");
  ASSERT_EQ(ref.size(), size_t((5 + 5 + 10) * 2));
  for (int ranks : {2, 3}) {
    SCOPED_TRACE("ranks " + std::to_string(ranks));
    const std::string dir = out("np" + std::to_string(ranks));
    const testing::CliRun r = mpirun(ranks, sweep(dir));
    ASSERT_EQ(r.exit_code, 0) << r.command << "\n" << r.err;
    EXPECT_EQ(r.out, "");  // --quiet on every rank
    // runs.jsonl in the same order, equal but for plan_ms
    EXPECT_EQ(runs_without_timing(dir + "/runs.jsonl"), ref);
    EXPECT_EQ(summary_without_timing(dir + "/summary.json"),
              summary_without_timing(out("one") + "/summary.json"));
    for (const char* log : {"empty.log", "window.log", "forest-2.log"})
      EXPECT_EQ(ompl_without_timing(testing::read_text(dir + "/" + log)),
                ompl_without_timing(testing::read_text(out("one") + "/" + log)))
          << log;
  }
  // each rank's shares of a named map's planners in one batch (the CUDA default): the same runs
  std::vector<std::string> fused = sweep(out("np2map"));
  fused.insert(fused.end(), {"--batch", "map", "--overlap", "on"});
  const testing::CliRun f = mpirun(2, fused);
  ASSERT_EQ(f.exit_code, 0) << f.command << "\n" << f.err;
  EXPECT_EQ(runs_without_timing(out("np2map") + "/runs.jsonl"), ref);
}

// The cuda backend (each rank on a GPU of its machine, ranks sharing one where there are more
// ranks than GPUs; a map's planners in one warp-per-plan batch): the runs are the single cuda
// process's, and those are the CPU backend's.
TEST_F(SweepMpi, CudaRanksWriteWhatOneProcessWrites) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA backend or device";
  const auto on = [&](const std::string& dir, const char* backend) {
    std::vector<std::string> a = sweep(dir);
    for (size_t i = 0; i + 1 < a.size(); ++i)
      if (a[i] == "--backend") a[i + 1] = backend;
    return a;
  };
  const testing::CliRun cpu = run(on(out("cpu"), "cpu"));
  ASSERT_EQ(cpu.exit_code, 0) << cpu.err;
  const testing::CliRun one = run(on(out("cuda1"), "cuda"));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const std::vector<nlohmann::json> ref = runs_without_timing(out("cuda1") + "/runs.jsonl");
  EXPECT_EQ(ref, runs_without_timing(out("cpu") + "/runs.jsonl"));
  for (int ranks : {2, 3}) {
    SCOPED_TRACE("ranks " + std::to_string(ranks));
    const std::string dir = out("cuda_np" + std::to_string(ranks));
    const testing::CliRun r = mpirun(ranks, on(dir, "cuda"));
    ASSERT_EQ(r.exit_code, 0) << r.command << "\n" << r.err;
    EXPECT_EQ(runs_without_timing(dir + "/runs.jsonl"), ref);
    EXPECT_EQ(summary_without_timing(dir + "/summary.json"),
              summary_without_timing(out("cuda1") + "/summary.json"));
  }
}

TEST_F(SweepMpi, FailedRankIsReportedAndResumeCompletesIt) {
  const testing::CliRun one = run(sweep(out("one")));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const auto ref = by_key(runs_without_timing(out("one") + "/runs.jsonl"));
  const std::string dir = out("failed");
  // rank 1 of 3 fails once it has planned its share of the first cell
  const testing::CliRun r = mpirun(3, sweep(dir), "AEROBATCH_TEST_FAIL_RANK=1");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("rank 1 failed at empty x rrtstar"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--resume"), std::string::npos) << r.err;
  const std::vector<nlohmann::json> kept = runs_without_timing(dir + "/runs.jsonl");
  // rank 1's shares of the 5 later cells are missing: 2 of 5 runs in the three named-map cells,
  // 3 of 10 in the two family cells
  EXPECT_EQ(kept.size(), ref.size() - (2 + 2 + 2 + 3 + 3));
  EXPECT_NE(r.err.find("12 missing runs"), std::string::npos) << r.err;
  for (const auto& kv : by_key(kept)) EXPECT_EQ(kv.second, ref.at(kv.first)) << kv.first;
  // the summary and logs of what was kept are written
  EXPECT_TRUE(std::filesystem::exists(dir + "/summary.json"));
  // --resume completes it: every run, equal to the single process's
  std::vector<std::string> again = sweep(dir);
  again.push_back("--resume");
  const testing::CliRun resumed = mpirun(2, again);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  const std::vector<nlohmann::json> all = runs_without_timing(dir + "/runs.jsonl");
  EXPECT_EQ(all.size(), ref.size());
  EXPECT_EQ(by_key(all), ref);
  EXPECT_EQ(summary_without_timing(dir + "/summary.json", true),
            summary_without_timing(out("one") + "/summary.json", true));
  for (const char* log : {"empty.log", "window.log", "forest-2.log"}) {
    // run order in the logs is the cell's order, whatever order runs.jsonl has
    EXPECT_EQ(ompl_without_timing(testing::read_text(dir + "/" + log)),
              ompl_without_timing(testing::read_text(out("one") + "/" + log)))
        << log;
  }
}

TEST_F(SweepMpi, KilledRankLosesOnlyUnwrittenCellsAndResumeCompletesIt) {
  const testing::CliRun one = run(sweep(out("one")));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const auto ref = by_key(runs_without_timing(out("one") + "/runs.jsonl"));
  const std::string dir = out("killed");
  // rank 2 of 3 exits at once after its first cell, as a killed process would: mpirun ends the
  // job (and names the rank); what rank 0 had written stays
  const testing::CliRun r =
      mpirun(3, sweep(dir), "AEROBATCH_TEST_FAIL_RANK=2 AEROBATCH_TEST_FAIL_HARD=1");
  EXPECT_NE(r.exit_code, 0);
  const std::vector<nlohmann::json> kept = runs_without_timing(dir + "/runs.jsonl");
  EXPECT_LT(kept.size(), ref.size());
  for (const auto& kv : by_key(kept)) EXPECT_EQ(kv.second, ref.at(kv.first)) << kv.first;
  std::vector<std::string> again = sweep(dir);
  again.push_back("--resume");
  const testing::CliRun resumed = mpirun(3, again);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(by_key(runs_without_timing(dir + "/runs.jsonl")), ref);
  EXPECT_EQ(summary_without_timing(dir + "/summary.json", true),
            summary_without_timing(out("one") + "/summary.json", true));
}

}  // namespace
}  // namespace aerobatch
