// aerobatch sweep: the OMPL benchmark logs (read back by an independent parser of OMPL's log
// grammar and checked against runs.jsonl), --config, family maps, the progress bar, --near.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/cli_fixture.h"

namespace aerobatch {
namespace {

class SweepCli : public testing::CliFixture {
 protected:
  void write(const std::string& path, const std::string& text) {
    std::ofstream f(path);
    f << text;
  }
};

std::vector<nlohmann::json> read_runs(const std::string& path) {
  std::vector<nlohmann::json> out;
  std::istringstream in(testing::read_text(path));
  std::string line;
  while (std::getline(in, line))
    if (!line.empty()) out.push_back(nlohmann::json::parse(line));
  return out;
}

// runs.jsonl without its timing field
std::vector<nlohmann::json> runs_without_timing(const std::string& path) {
  std::vector<nlohmann::json> runs = read_runs(path);
  for (nlohmann::json& j : runs) j.erase("plan_ms");
  return runs;
}

// ---- an OMPL benchmark log, parsed as ompl_benchmark_statistics.py does (OMPL's documented
// grammar), sharing no code with the writer ----------------------------------------------------
struct LogPlanner {
  std::string name;
  std::vector<std::string> common;
  std::vector<std::string> properties;                          // "solved BOOLEAN", ...
  std::vector<std::vector<std::string>> runs;                   // one value per property
  std::vector<std::string> progress_properties;                 // "best cost REAL", ...
  std::vector<std::vector<std::vector<std::string>>> progress;  // run -> sample -> values
};

struct LogExperiment {
  std::string version, name, host;
  std::map<std::string, std::string> properties;
  int64_t runs_per_planner = -1;
  double seconds_per_run = -1, mb_per_run = -1, total_s = -1;
  std::vector<std::string> enums;
  std::vector<LogPlanner> planners;
};

std::vector<std::string> split_on(const std::string& s, const std::string& sep) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t p = s.find(sep, start);
    if (p == std::string::npos) {
      out.push_back(s.substr(start));
      return out;
    }
    out.push_back(s.substr(start, p - start));
    start = p + sep.size();
  }
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// leading integer of "N something", with the expected suffix
int64_t count_line(const std::string& line, const std::string& suffix) {
  EXPECT_TRUE(ends_with(line, suffix)) << "'" << line << "' does not end with '" << suffix << "'";
  return std::stoll(line.substr(0, line.find(' ')));
}

LogExperiment parse_ompl_log(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> lines;
  std::string l;
  while (std::getline(in, l)) lines.push_back(l);
  size_t i = 0;
  auto next = [&]() -> std::string {
    if (i >= lines.size()) {
      ADD_FAILURE() << "log ends early";
      return "";
    }
    return lines[i++];
  };
  LogExperiment e;
  std::string line = next();
  if (line.find(" version ") != std::string::npos) {
    e.version = line;
    line = next();
  }
  EXPECT_EQ(line.rfind("Experiment ", 0), 0u) << line;
  e.name = line.substr(11);
  line = next();
  if (ends_with(line, " experiment properties")) {
    const int64_t n = count_line(line, " experiment properties");
    for (int64_t k = 0; k < n; ++k) {
      const std::vector<std::string> kv = split_on(next(), " = ");
      EXPECT_EQ(kv.size(), 2u);
      e.properties[kv[0]] = kv.size() > 1 ? kv[1] : "";
    }
    line = next();
  }
  EXPECT_EQ(line.rfind("Running on ", 0), 0u) << line;
  e.host = line.substr(11);
  EXPECT_EQ(next().rfind("Starting at ", 0), 0u);
  for (int block = 0; block < 2; ++block) {  // setup, then the optional cpu info
    EXPECT_EQ(next(), "<<<|");
    while (i < lines.size() && lines[i] != "|>>>") ++i;
    EXPECT_EQ(next(), "|>>>");
  }
  count_line(next(), " is the random seed");
  line = next();
  EXPECT_TRUE(ends_with(line, " seconds per run"));
  e.seconds_per_run = std::stod(line);
  line = next();
  EXPECT_TRUE(ends_with(line, " MB per run"));
  e.mb_per_run = std::stod(line);
  e.runs_per_planner = count_line(next(), " runs per planner");
  line = next();
  EXPECT_TRUE(ends_with(line, " seconds spent to collect the data"));
  e.total_s = std::stod(line);
  const int64_t n_enums = count_line(next(), " enum type");
  for (int64_t k = 0; k < n_enums; ++k) e.enums.push_back(next());
  const int64_t n_planners = count_line(next(), " planners");
  for (int64_t p = 0; p < n_planners; ++p) {
    LogPlanner pl;
    pl.name = next();
    const int64_t n_common = count_line(next(), " common properties");
    for (int64_t k = 0; k < n_common; ++k) {
      pl.common.push_back(next());
      EXPECT_NE(pl.common.back().find(" = "), std::string::npos);
    }
    const int64_t n_props = count_line(next(), " properties for each run");
    for (int64_t k = 0; k < n_props; ++k) pl.properties.push_back(next());
    const int64_t n_runs = count_line(next(), " runs");
    for (int64_t r = 0; r < n_runs; ++r) {
      std::vector<std::string> values = split_on(next(), "; ");
      EXPECT_EQ(values.back(), "");  // every value ends with "; "
      values.pop_back();
      EXPECT_EQ(int64_t(values.size()), n_props);
      pl.runs.push_back(values);
    }
    line = next();
    if (line != ".") {
      const int64_t n_prog = count_line(line, " progress properties for each run");
      for (int64_t k = 0; k < n_prog; ++k) pl.progress_properties.push_back(next());
      const int64_t n_prog_runs = count_line(next(), " runs");
      for (int64_t r = 0; r < n_prog_runs; ++r) {
        std::vector<std::vector<std::string>> samples;
        std::vector<std::string> parts = split_on(next(), ";");
        EXPECT_EQ(parts.back(), "");
        parts.pop_back();
        for (const std::string& s : parts) {
          std::vector<std::string> v = split_on(s, ",");
          EXPECT_EQ(v.back(), "");
          v.pop_back();
          EXPECT_EQ(int64_t(v.size()), n_prog);
          samples.push_back(v);
        }
        pl.progress.push_back(samples);
      }
      EXPECT_EQ(next(), ".");
    }
    e.planners.push_back(pl);
  }
  EXPECT_EQ(i, lines.size()) << "text after the last planner";
  return e;
}

std::string value_of(const LogPlanner& p, size_t run, const std::string& property) {
  for (size_t k = 0; k < p.properties.size(); ++k)
    if (p.properties[k] == property) return p.runs[run][k];
  ADD_FAILURE() << "no property " << property;
  return "";
}

TEST_F(SweepCli, OmplLogsMatchTheRuns) {
  const std::string dir = out("s");
  const testing::CliRun r =
      run({"sweep", "--maps", "empty,window,forest:2", "--planners", "rrt,informed", "--seeds",
           "3:6", "--iters", "300", "--backend", "cpu", "--quiet", "--out", dir});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "");
  const std::vector<nlohmann::json> runs = read_runs(dir + "/runs.jsonl");
  ASSERT_EQ(runs.size(), size_t((1 + 1 + 2) * 2 * 3));
  for (const std::string map : {"empty", "window", "forest:2"}) {
    SCOPED_TRACE(map);
    const std::string file = map == "forest:2" ? "forest-2.log" : map + ".log";
    const LogExperiment e = parse_ompl_log(testing::read_text(dir + "/" + file));
    EXPECT_EQ(e.version.rfind("aerobatch version ", 0), 0u);
    EXPECT_EQ(e.name, map);
    EXPECT_EQ(e.properties.at("iterations INTEGER"), "300");
    EXPECT_EQ(e.enums.size(), 1u);
    EXPECT_EQ(e.enums[0].rfind("status|", 0), 0u);
    ASSERT_EQ(e.planners.size(), 2u);
    const int64_t per_planner = (map == "forest:2" ? 2 : 1) * 3;
    EXPECT_EQ(e.runs_per_planner, per_planner);
    double total_s = 0.0;
    for (const LogPlanner& p : e.planners) {
      SCOPED_TRACE(p.name);
      const std::string planner = p.name.substr(p.name.find('_') + 1);
      EXPECT_TRUE(planner == "rrt" || planner == "informed");
      // the runs of this cell in runs.jsonl, in order
      std::vector<const nlohmann::json*> cell;
      for (const nlohmann::json& j : runs)
        if (j["map"] == map && j["planner"] == planner) cell.push_back(&j);
      ASSERT_EQ(int64_t(cell.size()), per_planner);
      ASSERT_EQ(p.runs.size(), cell.size());
      ASSERT_EQ(p.progress.size(), cell.size());
      for (const char* prop : {"solved BOOLEAN", "time REAL", "graph states INTEGER",
                               "iterations INTEGER", "solution length REAL", "status ENUM"})
        EXPECT_NE(std::find(p.properties.begin(), p.properties.end(), prop), p.properties.end())
            << prop;
      EXPECT_TRUE(std::is_sorted(p.properties.begin(), p.properties.end()));
      for (size_t k = 0; k < cell.size(); ++k) {
        const nlohmann::json& j = *cell[k];
        const bool ok = j["success"].get<bool>();
        EXPECT_EQ(value_of(p, k, "solved BOOLEAN"), ok ? "1" : "0");
        EXPECT_EQ(value_of(p, k, "status ENUM"), ok ? "6" : "4");
        EXPECT_EQ(value_of(p, k, "seed INTEGER"), std::to_string(j["seed"].get<uint64_t>()));
        EXPECT_EQ(value_of(p, k, "world INTEGER"), std::to_string(j.value("world", uint64_t(0))));
        EXPECT_EQ(std::stoll(value_of(p, k, "graph states INTEGER")), j["nodes"].get<int64_t>());
        EXPECT_EQ(std::stoll(value_of(p, k, "iterations INTEGER")), j["iterations"].get<int64_t>());
        EXPECT_EQ(std::stoll(value_of(p, k, "edge checks INTEGER")),
                  j["edge_checks"].get<int64_t>());
        EXPECT_EQ(std::stod(value_of(p, k, "time REAL")), j["plan_ms"].get<double>() / 1000.0);
        total_s += j["plan_ms"].get<double>() / 1000.0;
        if (ok) {
          EXPECT_EQ(std::stod(value_of(p, k, "solution length REAL")), j["cost"].get<double>());
          EXPECT_EQ(std::stoll(value_of(p, k, "solution segments INTEGER")),
                    int64_t(j["path"].size()) - 1);
        } else {
          EXPECT_EQ(value_of(p, k, "solution length REAL"), "");
        }
        // progress: one sample per improvement, best cost and iteration as in the history
        ASSERT_EQ(p.progress_properties,
                  (std::vector<std::string>{"best cost REAL", "iterations INTEGER", "time REAL"}));
        const nlohmann::json& hist = j["history"];
        ASSERT_EQ(p.progress[k].size(), hist.size());
        double last_time = -1.0;
        for (size_t h = 0; h < hist.size(); ++h) {
          EXPECT_EQ(std::stod(p.progress[k][h][0]), hist[h][1].get<double>());
          EXPECT_EQ(std::stoll(p.progress[k][h][1]), hist[h][0].get<int64_t>());
          const double t = std::stod(p.progress[k][h][2]);
          EXPECT_GT(t, last_time);  // OMPL's progress table is keyed by (run, time)
          last_time = t;
        }
      }
    }
    EXPECT_NEAR(e.total_s, total_s, 1e-9 + 1e-9 * total_s);
  }
}

TEST_F(SweepCli, ConfigFileAndFlagsOverrideIt) {
  const std::string cfg = in("sweep.json");
  write(cfg,
        R"({"maps": ["empty", "window"], "planners": "rrt,rrtstar", "seeds": [2, 4],
            "iters": 400, "margin": 0.1, "backend": "cpu"})");
  const std::string dir = out("c");
  // --iters on the command line wins over the file's 400
  const testing::CliRun r =
      run({"sweep", "--config", cfg, "--iters", "250", "--quiet", "--out", dir});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<nlohmann::json> runs = read_runs(dir + "/runs.jsonl");
  ASSERT_EQ(runs.size(), 2u * 2u * 2u);
  for (const nlohmann::json& j : runs) {
    EXPECT_EQ(j["iters"], 250);
    EXPECT_TRUE(j["seed"] == 2 || j["seed"] == 3);
    EXPECT_TRUE(j["map"] == "empty" || j["map"] == "window");
  }
  const nlohmann::json s = nlohmann::json::parse(testing::read_text(dir + "/summary.json"));
  EXPECT_NEAR(s["margin_m"].get<double>(), 0.1, 1e-6);
  EXPECT_EQ(s["backend"], "cpu");
  // the same sweep from flags alone gives the same runs (the config is only another spelling)
  const testing::CliRun f =
      run({"sweep", "--maps", "empty,window", "--planners", "rrt,rrtstar", "--seeds", "2:4",
           "--iters", "250", "--margin", "0.1", "--backend", "cpu", "--quiet", "--out", out("f")});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const std::vector<nlohmann::json> flag_runs = read_runs(out("f") + "/runs.jsonl");
  ASSERT_EQ(flag_runs.size(), runs.size());
  for (size_t k = 0; k < runs.size(); ++k) {
    nlohmann::json a = runs[k], b = flag_runs[k];
    a.erase("plan_ms");
    b.erase("plan_ms");
    EXPECT_EQ(a, b);
  }
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(out("f"));

  // bad config: one line naming the key (and the file), nothing written
  write(cfg, R"({"maps": "empty", "itres": 300})");
  expect_failure({"sweep", "--config", cfg, "--out", out("d")}, "'itres'");
  write(cfg, R"({"maps": "empty", "iters": 0})");
  const testing::CliRun bad =
      expect_failure({"sweep", "--config", cfg, "--out", out("d")}, "iters in " + cfg);
  EXPECT_NE(bad.err.find("'0'"), std::string::npos) << bad.err;
  write(cfg, R"({"maps": 3})");
  expect_failure({"sweep", "--config", cfg, "--out", out("d")}, "maps in " + cfg);
  write(cfg, R"(["empty"])");
  expect_failure({"sweep", "--config", cfg, "--out", out("d")}, "--config");
  write(cfg, R"({"maps": "empty",)");
  expect_failure({"sweep", "--config", cfg, "--out", out("d")}, "--config");
  expect_failure({"sweep", "--config", in("missing.json"), "--out", out("d")}, "--config");
  // a flag's bad value is still named by the flag, even with a config
  write(cfg, R"({"maps": "empty"})");
  expect_failure({"sweep", "--config", cfg, "--seeds", "4:2", "--out", out("d")}, "--seeds");
}

TEST_F(SweepCli, FamilyMapsPlanEveryWorldWithEverySeed) {
  const std::string dir = out("fam");
  const testing::CliRun r =
      run({"sweep", "--maps", "forest:3,maze:2", "--planners", "rrtstar", "--seeds", "7:9",
           "--iters", "300", "--backend", "cpu", "--out", dir});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("forest:3"), std::string::npos);
  const std::vector<nlohmann::json> runs = read_runs(dir + "/runs.jsonl");
  ASSERT_EQ(runs.size(), size_t(3 * 2 + 2 * 2));
  // world-major within a cell: (world 0, seed 7), (0, 8), (1, 7), ...
  for (size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(runs[k]["map"], "forest:3");
    EXPECT_EQ(runs[k]["family"], "forest");
    EXPECT_EQ(runs[k]["world"], k / 2);
    EXPECT_EQ(runs[k]["seed"], 7 + k % 2);
    EXPECT_EQ(runs[k]["world_seed"], 0);
  }
  const nlohmann::json s = nlohmann::json::parse(testing::read_text(dir + "/summary.json"));
  ASSERT_EQ(s["cells"].size(), 2u);
  EXPECT_EQ(s["cells"][0]["runs"], 6);
  EXPECT_EQ(s["cells"][0]["worlds"], 3);

  // a run does not depend on its batch: world 2 with seed 8 planned in another batch
  const testing::CliRun one =
      run({"sweep", "--maps", "forest:3", "--planners", "rrtstar", "--seeds", "8:9", "--iters",
           "300", "--backend", "cpu", "--quiet", "--out", out("one")});
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const std::vector<nlohmann::json> alone = read_runs(out("one") + "/runs.jsonl");
  ASSERT_EQ(alone.size(), 3u);
  EXPECT_EQ(alone[2]["world"], 2);
  EXPECT_EQ(alone[2]["path"], runs[5]["path"]);
  EXPECT_EQ(alone[2]["cost"], runs[5]["cost"]);
  EXPECT_EQ(alone[2]["edge_checks"], runs[5]["edge_checks"]);
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(out("one"));

  for (const char* bad : {"forest:0", "moon:3", "forest:x", "forest:", "empty,empty"})
    expect_failure({"sweep", "--maps", bad, "--out", out("d")}, "--maps");
  expect_failure({"sweep", "--planners", "rrt,rrt", "--out", out("d")}, "--planners");
  expect_failure({"sweep", "--maps", "forest:2", "--world-seed", "-1", "--out", out("d")},
                 "--world-seed");
}

TEST_F(SweepCli, ProgressGoesToStderrOnly) {
  const std::vector<std::string> base = {"sweep", "--maps",    "empty,window", "--planners",
                                         "rrt",   "--seeds",   "0:2",          "--iters",
                                         "200",   "--backend", "cpu",          "--out"};
  std::vector<std::string> a = base;
  a.push_back(out("p"));
  a.push_back("--progress");
  const testing::CliRun r = run(a);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("cells 2/2, runs 4/4"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("ETA"), std::string::npos);
  EXPECT_EQ(r.out.find("cells"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find('\r'), std::string::npos);
  // not a terminal and no --progress: no bar; --quiet silences it even with --progress
  std::vector<std::string> b = base;
  b.push_back(out("q"));
  const testing::CliRun plain = run(b);
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_EQ(plain.err, "");
  std::vector<std::string> c = base;
  c.push_back(out("r"));
  c.push_back("--progress");
  c.push_back("--quiet");
  const testing::CliRun quiet = run(c);
  ASSERT_EQ(quiet.exit_code, 0) << quiet.err;
  EXPECT_EQ(quiet.err, "");
  EXPECT_EQ(quiet.out, "");
}

TEST_F(SweepCli, FailureKeepsFinishedCellsAndResumeCompletesThem) {
  const std::vector<std::string> args = {"sweep",       "--maps",    "empty,window", "--planners",
                                         "rrt,rrtstar", "--seeds",   "0:3",          "--iters",
                                         "200",         "--backend", "cpu",          "--quiet"};
  std::vector<std::string> clean = args, failing = args;
  clean.insert(clean.end(), {"--out", out("clean")});
  failing.insert(failing.end(), {"--out", out("f")});
  const testing::CliRun ok = run(clean);
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const std::vector<nlohmann::json> ref = runs_without_timing(out("clean") + "/runs.jsonl");
  ASSERT_EQ(ref.size(), 12u);

  // the test hook fails the (only) rank after its first cell: reported, the first cell kept
  testing::CliRun r;  // run() has no environment: the hook is set for this one command
  {
    std::string cmd = "AEROBATCH_TEST_FAIL_RANK=0 " + testing::shell_quote(AEROBATCH_CLI_PATH);
    for (const std::string& a : failing) cmd += " " + testing::shell_quote(a);
    const std::string err = out("f_err.txt");
    const int status = std::system((cmd + " 2>" + testing::shell_quote(err)).c_str());
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.err = testing::read_text(err);
    std::filesystem::remove(err);
  }
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err.rfind("error: rank 0 failed at empty x rrtstar", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("9 missing runs"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--resume"), std::string::npos) << r.err;
  std::vector<nlohmann::json> kept = runs_without_timing(out("f") + "/runs.jsonl");
  ASSERT_EQ(kept.size(), 3u);
  for (size_t k = 0; k < kept.size(); ++k) EXPECT_EQ(kept[k], ref[k]);

  // a line cut short by a kill is dropped, not refused
  {
    std::ofstream f(out("f") + "/runs.jsonl", std::ios::app);
    f << R"({"map":"window","planner":"rr)";
  }
  failing.push_back("--resume");
  const testing::CliRun resumed = run(failing);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(runs_without_timing(out("f") + "/runs.jsonl"),
            ref);  // same order: cells after the first
  nlohmann::json a = nlohmann::json::parse(testing::read_text(out("f") + "/summary.json"));
  nlohmann::json b = nlohmann::json::parse(testing::read_text(out("clean") + "/summary.json"));
  for (nlohmann::json* s : {&a, &b}) {
    for (const char* k : {"planning_ms_now", "host_ms_now", "planned_now", "threads"}) s->erase(k);
    for (nlohmann::json& c : (*s)["cells"]) c.erase("plan_ms_mean");
  }
  EXPECT_EQ(a, b);
}

// --batch map plans a named map's planners in one batch (the CUDA default): the same records as
// a batch per cell, but for plan_ms; family maps stay per cell; a bad value is refused.
TEST_F(SweepCli, MapBatchesGiveTheRecordsOfCellBatches) {
  const std::vector<std::string> args = {
      "sweep",   "--maps", "window,empty:2", "--planners", "rrt,informed,rrtstar",
      "--seeds", "5:9",    "--iters",        "300",        "--backend",
      "cpu",     "--quiet"};
  std::vector<std::string> cell = args, map = args;
  cell.insert(cell.end(), {"--batch", "cell", "--out", out("cell")});
  map.insert(map.end(), {"--batch", "map", "--out", out("map")});
  for (const auto& a : {cell, map}) {
    const testing::CliRun r = run(a);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const std::vector<nlohmann::json> a = runs_without_timing(out("cell") + "/runs.jsonl");
  ASSERT_EQ(a.size(), size_t(3 * 4 + 3 * 2 * 4));
  EXPECT_EQ(runs_without_timing(out("map") + "/runs.jsonl"), a);
  // a map batch's runs share one plan_ms: the batch's time per run
  const std::vector<nlohmann::json> m = read_runs(out("map") + "/runs.jsonl");
  for (size_t k = 1; k < 12; ++k) EXPECT_EQ(m[k]["plan_ms"], m[0]["plan_ms"]);
  std::filesystem::remove_all(out("cell"));
  std::filesystem::remove_all(out("map"));
  std::vector<std::string> bad = args;
  bad.insert(bad.end(), {"--batch", "planner", "--out", out("bad")});
  expect_failure(bad, "--batch");
}

// --overlap on (the cuda default): the next named map's batch is planned on a second thread while
// this one's records are built; the records are those of cell batches, also when a resume starts
// in the middle of the sweep and a family map sits between named ones.
TEST_F(SweepCli, OverlapPlansTheNextMapAheadWithTheSameRecords) {
  const std::vector<std::string> args = {
      "sweep",      "--maps",      "window,empty:2,empty,forest_sparse",
      "--planners", "rrt,rrtstar", "--seeds",
      "5:8",        "--iters",     "300",
      "--backend",  "cpu",         "--quiet"};
  std::vector<std::string> cell = args, ahead = args;
  cell.insert(cell.end(), {"--batch", "cell", "--overlap", "off", "--out", out("cell")});
  ahead.insert(ahead.end(), {"--batch", "map", "--overlap", "on", "--out", out("ahead")});
  for (const auto& a : {cell, ahead}) {
    const testing::CliRun r = run(a);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const std::vector<nlohmann::json> ref = runs_without_timing(out("cell") + "/runs.jsonl");
  ASSERT_EQ(ref.size(), size_t(2 * 3 * (1 + 2 + 1 + 1)));
  EXPECT_EQ(runs_without_timing(out("ahead") + "/runs.jsonl"), ref);
  // keep the first 8 runs (window's, and part of the family's), resume the rest ahead
  {
    const std::string text = testing::read_text(out("ahead") + "/runs.jsonl");
    size_t end = 0;
    for (int line = 0; line < 8; ++line) end = text.find('\n', end) + 1;
    std::ofstream f(out("ahead") + "/runs.jsonl", std::ios::trunc);
    f << text.substr(0, end);
  }
  std::vector<std::string> resume = ahead;
  resume.push_back("--resume");
  const testing::CliRun r = run(resume);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(runs_without_timing(out("ahead") + "/runs.jsonl"), ref);
  std::filesystem::remove_all(out("cell"));
  std::filesystem::remove_all(out("ahead"));
  std::vector<std::string> bad = args;
  bad.insert(bad.end(), {"--overlap", "sometimes", "--out", out("bad")});
  expect_failure(bad, "--overlap");
}

// --near k-nearest: every rewiring run plans with the k(n) nearest nodes, exactly as `aerobatch
// plan --k-nearest` plans the same seed, and not as the ball does; the mode is in every record,
// in summary.json and in the OMPL log.
TEST_F(SweepCli, NearKNearestPlansAsPlanDoes) {
  const std::vector<std::string> args = {"sweep",   "--maps",    "empty", "--planners",
                                         "rrtstar", "--seeds",   "5:8",   "--iters",
                                         "300",     "--backend", "cpu",   "--quiet"};
  std::vector<std::string> knn = args, ball = args;
  knn.insert(knn.end(), {"--near", "k-nearest", "--out", out("knn")});
  ball.insert(ball.end(), {"--out", out("ball")});
  for (const auto& a : {knn, ball}) {
    const testing::CliRun r = run(a);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const std::vector<nlohmann::json> k = read_runs(out("knn") + "/runs.jsonl");
  const std::vector<nlohmann::json> b = read_runs(out("ball") + "/runs.jsonl");
  ASSERT_EQ(k.size(), 3u);
  ASSERT_EQ(b.size(), 3u);
  int differ = 0;
  for (size_t i = 0; i < k.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(k[i]["near"], "k-nearest");
    EXPECT_EQ(b[i]["near"], "ball");
    ASSERT_EQ(k[i]["seed"], b[i]["seed"]);
    ASSERT_TRUE(k[i]["success"].get<bool>());  // every seed solves the empty map in 300
    const std::string seed = std::to_string(k[i]["seed"].get<uint64_t>());
    const testing::CliRun one =
        run({"plan", "--map", "empty", "--planner", "rrtstar", "--seed", seed, "--iters", "300",
             "--k-nearest", "--backend", "cpu", "--quiet", "--out", out("one.json")});
    ASSERT_EQ(one.exit_code, 0) << one.err;
    const nlohmann::json alone = nlohmann::json::parse(testing::read_text(out("one.json")));
    std::filesystem::remove(out("one.json"));
    EXPECT_EQ(k[i]["cost"], alone["cost"]);
    EXPECT_EQ(k[i]["path"], alone["path"]);
    EXPECT_EQ(k[i]["rewires"], alone["rewires"]);
    EXPECT_EQ(k[i]["distance_queries"], alone["distance_queries"]);
    differ += k[i]["cost"] != b[i]["cost"];
  }
  EXPECT_GT(differ, 0) << "--near k-nearest planned as the ball does";
  const nlohmann::json s = nlohmann::json::parse(testing::read_text(out("knn") + "/summary.json"));
  EXPECT_EQ(s["near"], "k-nearest");
  EXPECT_NEAR(s["k_scale"].get<double>(), 1.1, 1e-6);
  const nlohmann::json sb =
      nlohmann::json::parse(testing::read_text(out("ball") + "/summary.json"));
  EXPECT_EQ(sb["near"], "ball");
  // the log: the setup names the mode, the planner's parameters say it (OMPL's use_k_nearest)
  const std::string klog = testing::read_text(out("knn") + "/empty.log");
  const std::string blog = testing::read_text(out("ball") + "/empty.log");
  EXPECT_NE(klog.find("--near k-nearest --k-scale 1.1"), std::string::npos) << klog;
  EXPECT_NE(klog.find("\nuse_k_nearest = 1\n"), std::string::npos) << klog;
  EXPECT_NE(klog.find("\nk_scale = 1.1\n"), std::string::npos) << klog;
  EXPECT_NE(blog.find("\nuse_k_nearest = 0\n"), std::string::npos) << blog;
  const LogExperiment e = parse_ompl_log(klog);
  ASSERT_EQ(e.planners.size(), 1u);
  EXPECT_EQ(e.planners[0].runs.size(), 3u);
}

TEST_F(SweepCli, BadNearOrKScaleIsRefusedBeforeAnyOutput) {
  const testing::CliRun r = expect_failure(
      {"sweep", "--maps", "empty", "--near", "foo", "--backend", "cpu", "--out", out("d")},
      "--near");
  EXPECT_NE(r.err.find("'foo'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("ball or k-nearest"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out("d")));
  for (const char* bad : {"1", "0.5", "1001", "x", "-2", ""}) {
    const testing::CliRun k = expect_failure(
        {"sweep", "--maps", "empty", "--k-scale", bad, "--backend", "cpu", "--out", out("d")},
        "--k-scale");
    EXPECT_NE(k.err.find("> 1 and <= 1000"), std::string::npos) << k.err;
  }
  EXPECT_FALSE(std::filesystem::exists(out("d")));
}

// --resume refuses the runs of another near set, naming --near; runs without the field (written
// before it existed) are ball runs.
TEST_F(SweepCli, ResumeRefusesAnotherNearSet) {
  const std::string dir = out("r");
  const std::vector<std::string> args = {"sweep",   "--maps",  "empty", "--planners",
                                         "rrtstar", "--iters", "200",   "--backend",
                                         "cpu",     "--quiet", "--out", dir};
  std::vector<std::string> two = args;
  two.insert(two.end(), {"--seeds", "0:2"});
  const testing::CliRun first = run(two);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const std::string before = testing::read_text(dir + "/runs.jsonl");
  std::vector<std::string> knn = args;
  knn.insert(knn.end(), {"--seeds", "0:3", "--near", "k-nearest", "--resume"});
  const testing::CliRun refused = run(knn);
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_EQ(refused.err.rfind("error: --near", 0), 0u) << refused.err;
  EXPECT_EQ(refused.err.find('\n'), refused.err.size() - 1) << refused.err;
  EXPECT_NE(refused.err.find("(ball)"), std::string::npos) << refused.err;
  EXPECT_EQ(testing::read_text(dir + "/runs.jsonl"), before);

  // an old runs.jsonl: no "near"; it resumes as ball and is refused as k-nearest
  {
    std::vector<nlohmann::json> runs = read_runs(dir + "/runs.jsonl");
    std::ofstream f(dir + "/runs.jsonl", std::ios::trunc);
    for (nlohmann::json& j : runs) {
      ASSERT_EQ(j["near"], "ball");
      j.erase("near");
      f << j.dump() << "\n";
    }
  }
  const testing::CliRun old_knn = run(knn);
  EXPECT_EQ(old_knn.exit_code, 2);
  EXPECT_EQ(old_knn.err.rfind("error: --near", 0), 0u) << old_knn.err;
  std::vector<std::string> more = args;
  more.insert(more.end(), {"--seeds", "0:3", "--resume"});
  const testing::CliRun resumed = run(more);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  const std::vector<nlohmann::json> all = read_runs(dir + "/runs.jsonl");
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[2]["seed"], 2);
  EXPECT_EQ(all[2]["near"], "ball");

  // a k-nearest sweep resumes only with its own k scale
  const std::string kdir = out("rk");
  std::vector<std::string> k2 = {"sweep",   "--maps",    "empty",     "--planners", "rrtstar",
                                 "--iters", "200",       "--backend", "cpu",        "--quiet",
                                 "--near",  "k-nearest", "--out",     kdir};
  std::vector<std::string> k2a = k2;
  k2a.insert(k2a.end(), {"--seeds", "0:2", "--k-scale", "2"});
  ASSERT_EQ(run(k2a).exit_code, 0);
  std::vector<std::string> k2b = k2;
  k2b.insert(k2b.end(), {"--seeds", "0:3", "--k-scale", "3", "--resume"});
  const testing::CliRun other_k = run(k2b);
  EXPECT_EQ(other_k.exit_code, 2);
  EXPECT_EQ(other_k.err.rfind("error: --k-scale", 0), 0u) << other_k.err;
  std::vector<std::string> k2c = k2;
  k2c.insert(k2c.end(), {"--seeds", "0:3", "--k-scale", "2", "--resume"});
  EXPECT_EQ(run(k2c).exit_code, 0);
  EXPECT_EQ(read_runs(kdir + "/runs.jsonl").size(), 3u);
}

TEST_F(SweepCli, NearAndKScaleFromConfigAndFlagsOverrideThem) {
  const std::string cfg = in("near.json");
  write(cfg, R"({"maps": "window", "planners": ["rrtstar"], "seeds": [5, 8], "iters": 300,
                 "backend": "cpu", "near": "k-nearest", "k_scale": 3})");
  const testing::CliRun c = run({"sweep", "--config", cfg, "--quiet", "--out", out("cfg")});
  ASSERT_EQ(c.exit_code, 0) << c.err;
  // the same from flags
  const std::vector<std::string> flags = {"sweep",   "--maps",    "window", "--planners",
                                          "rrtstar", "--seeds",   "5:8",    "--iters",
                                          "300",     "--backend", "cpu",    "--quiet"};
  std::vector<std::string> f3 = flags, f11 = flags, ball = flags;
  f3.insert(f3.end(), {"--near", "k-nearest", "--k-scale", "3", "--out", out("f3")});
  f11.insert(f11.end(), {"--near", "k-nearest", "--out", out("f11")});
  ball.insert(ball.end(), {"--out", out("ball")});
  for (const auto& a : {f3, f11, ball}) {
    const testing::CliRun r = run(a);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const std::vector<nlohmann::json> from_cfg = runs_without_timing(out("cfg") + "/runs.jsonl");
  ASSERT_EQ(from_cfg.size(), 3u);
  for (const nlohmann::json& j : from_cfg) EXPECT_EQ(j["near"], "k-nearest");
  EXPECT_EQ(from_cfg, runs_without_timing(out("f3") + "/runs.jsonl"));
  // k_scale takes effect: s = 3 is not s = 1.1 for some seed
  EXPECT_NE(from_cfg, runs_without_timing(out("f11") + "/runs.jsonl"));
  const nlohmann::json s = nlohmann::json::parse(testing::read_text(out("cfg") + "/summary.json"));
  EXPECT_EQ(s["near"], "k-nearest");
  EXPECT_EQ(s["k_scale"], 3.0);

  // flags win over the file: --near ball gives the ball runs, --k-scale 1.1 the s = 1.1 runs
  const testing::CliRun o =
      run({"sweep", "--config", cfg, "--near", "ball", "--quiet", "--out", out("o")});
  ASSERT_EQ(o.exit_code, 0) << o.err;
  EXPECT_EQ(runs_without_timing(out("o") + "/runs.jsonl"),
            runs_without_timing(out("ball") + "/runs.jsonl"));
  const testing::CliRun o2 =
      run({"sweep", "--config", cfg, "--k-scale", "1.1", "--quiet", "--out", out("o2")});
  ASSERT_EQ(o2.exit_code, 0) << o2.err;
  EXPECT_EQ(runs_without_timing(out("o2") + "/runs.jsonl"),
            runs_without_timing(out("f11") + "/runs.jsonl"));
  for (const char* d : {"cfg", "f3", "f11", "ball", "o", "o2"}) std::filesystem::remove_all(out(d));

  // bad values in the file are named by key and file
  write(cfg, R"({"maps": "empty", "near": "knn"})");
  const testing::CliRun bn =
      expect_failure({"sweep", "--config", cfg, "--out", out("d")}, "near in " + cfg);
  EXPECT_NE(bn.err.find("ball or k-nearest"), std::string::npos) << bn.err;
  write(cfg, R"({"maps": "empty", "near": 1})");
  expect_failure({"sweep", "--config", cfg, "--out", out("d")}, "near in " + cfg);
  write(cfg, R"({"maps": "empty", "k_scale": 1})");
  expect_failure({"sweep", "--config", cfg, "--out", out("d")}, "k_scale in " + cfg);
  // a flag's bad value is named by the flag
  expect_failure({"sweep", "--config", cfg, "--k-scale", "0", "--out", out("d")}, "--k-scale");
}

}  // namespace
}  // namespace aerobatch
