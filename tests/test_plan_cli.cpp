// aerobatch plan and aerobatch sweep: outputs, --resume, and the one-line error contract.
#include <gtest/gtest.h>

#include <cstring>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "envs/maps/named_maps.h"
#include "host/npy.h"
#include "tests/support/cli_fixture.h"

namespace aerobatch {
namespace {

class PlanCli : public testing::CliFixture {};

int count_lines(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

TEST_F(PlanCli, PlanWritesThePath) {
  const testing::CliRun r = run({"plan", "--map", "window", "--planner", "rrtstar", "--seed", "3",
                                 "--iters", "600", "--backend", "cpu", "--out", out("p.json")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(testing::read_text(out("p.json")));
  EXPECT_EQ(j["map"], "window");
  EXPECT_EQ(j["planner"], "rrtstar");
  EXPECT_EQ(j["seed"], 3);
  EXPECT_EQ(j["iterations"], 600);
  ASSERT_TRUE(j["success"].get<bool>());
  EXPECT_GE(j["path"].size(), 2u);
  EXPECT_EQ(j["path"][0][0], 4.0);
  EXPECT_NE(r.out.find("cost"), std::string::npos);
}

TEST_F(PlanCli, SweepTableRunsAndResume) {
  const std::string dir = out("sweep");
  const std::vector<std::string> args = {"sweep",
                                         "--maps",
                                         "empty,window",
                                         "--planners",
                                         "rrt,rrtstar,informed",
                                         "--seeds",
                                         "5:8",
                                         "--iters",
                                         "300",
                                         "--backend",
                                         "cpu",
                                         "--out",
                                         dir};
  const testing::CliRun r = run(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("paired"), std::string::npos);
  EXPECT_NE(r.out.find("rrt - rrtstar"), std::string::npos);
  const std::string runs = testing::read_text(dir + "/runs.jsonl");
  EXPECT_EQ(count_lines(runs), 2 * 3 * 3);
  std::istringstream in(runs);
  std::string line;
  while (std::getline(in, line)) {
    const nlohmann::json j = nlohmann::json::parse(line);
    for (const char* key :
         {"map", "planner", "seed", "success", "cost", "path", "iterations", "nodes", "plan_ms"})
      EXPECT_TRUE(j.contains(key)) << key;
  }
  const nlohmann::json s = nlohmann::json::parse(testing::read_text(dir + "/summary.json"));
  EXPECT_EQ(s["cells"].size(), 6u);
  EXPECT_EQ(s["paired"].size(), 4u);
  // the same folder again without --resume: refused, nothing changed
  const testing::CliRun again = run(args);
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_EQ(again.err.rfind("error: --out", 0), 0u) << again.err;
  // --resume with more seeds: only the new ones are planned
  std::vector<std::string> more = args;
  more[6] = "5:10";
  more.push_back("--resume");
  const testing::CliRun r2 = run(more);
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  const std::string runs2 = testing::read_text(dir + "/runs.jsonl");
  EXPECT_EQ(count_lines(runs2), 2 * 3 * 5);
  EXPECT_EQ(runs2.substr(0, runs.size()), runs);  // append-only
  // a resumed run adds nothing when everything is done
  const testing::CliRun r3 = run(more);
  ASSERT_EQ(r3.exit_code, 0) << r3.err;
  EXPECT_EQ(testing::read_text(dir + "/runs.jsonl"), runs2);
  // a run of the sweep's batch equals the same run planned alone by `aerobatch plan`
  const testing::CliRun one = run({"plan", "--map", "window", "--planner", "rrtstar", "--seed", "6",
                                   "--iters", "300", "--backend", "cpu", "--out", out("one.json")});
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const nlohmann::json alone = nlohmann::json::parse(testing::read_text(out("one.json")));
  bool found = false;
  std::istringstream all(runs2);
  while (std::getline(all, line)) {
    const nlohmann::json j = nlohmann::json::parse(line);
    if (j["map"] != "window" || j["planner"] != "rrtstar" || j["seed"] != 6) continue;
    found = true;
    EXPECT_EQ(j["path"], alone["path"]);
    EXPECT_EQ(j["cost"], alone["cost"]);
    EXPECT_EQ(j["edge_checks"], alone["edge_checks"]);
  }
  EXPECT_TRUE(found);
}

TEST_F(PlanCli, WorldsMapExportsTheNamedMap) {
  const testing::CliRun r =
      run({"worlds", "--map", "forest_dense", "--backend", "cpu", "--out", out("m.npy")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const NpyArray a = read_npy(out("m.npy"), "m.npy");
  EXPECT_EQ(a.dtype, NpyDtype::kFloat32);
  EXPECT_EQ(a.shape, (std::vector<int64_t>{1, 24, 80, 80}));
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kForestDense);
  const std::vector<float> ref = w.esdf.to_host();
  ASSERT_EQ(a.data.size(), ref.size() * 4);
  EXPECT_EQ(std::memcmp(a.data.data(), ref.data(), a.data.size()), 0);
  const nlohmann::json j = nlohmann::json::parse(testing::read_text(out("m.json")));
  EXPECT_EQ(j["envs"][0]["map"], "forest_dense");
  EXPECT_EQ(j["envs"][0]["free_voxels"], w.free_voxels);
  EXPECT_EQ(j["envs"][0]["params"]["map_seed"], 12);
  std::filesystem::remove(out("m.npy"));
  std::filesystem::remove(out("m.json"));
  expect_failure({"worlds", "--map", "forest", "--out", out("m.npy")}, "--map");
  expect_failure({"worlds", "--map", "empty", "--family", "forest", "--out", out("m.npy")},
                 "--map");
  expect_failure({"worlds", "--out", out("m.npy")}, "--family");
}

TEST_F(PlanCli, BadInputIsOneLine) {
  expect_failure(
      {"plan", "--map", "moon", "--planner", "rrt", "--seed", "1", "--out", out("x.json")},
      "--map");
  expect_failure(
      {"plan", "--map", "empty", "--planner", "prm", "--seed", "1", "--out", out("x.json")},
      "--planner");
  expect_failure({"plan", "--map", "empty", "--planner", "rrt", "--seed", "1", "--iters", "0",
                  "--out", out("x.json")},
                 "--iters");
  expect_failure({"sweep", "--maps", "empty,moon", "--out", out("d")}, "--maps");
  expect_failure({"sweep", "--seeds", "10:5", "--out", out("d")}, "--seeds");
  expect_failure({"sweep", "--planners", "rrt,x", "--out", out("d")}, "--planners");
  expect_failure({"sweep", "--margin", "-1", "--out", out("d")}, "--margin");
  expect_failure({"sweep", "--margin", " 0.1", "--out", out("d")}, "--margin");
}

}  // namespace
}  // namespace aerobatch
