// aerobatch plan --events and --k-nearest: the event log file (README, "Event logs") agrees with
// the run it logs, and bad combinations are one-line errors that leave nothing behind.
#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/support/cli_fixture.h"

namespace aerobatch {
namespace {

class PlanEventsCli : public testing::CliFixture {};

TEST_F(PlanEventsCli, PlanWritesTheEventLog) {
  for (bool k : {false, true}) {
    SCOPED_TRACE(k ? "k-nearest" : "radius");
    std::vector<std::string> args = {"plan",   "--map", "window",      "--planner", "informed",
                                     "--seed", "3",     "--iters",     "400",       "--backend",
                                     "cpu",    "--out", out("p.json"), "--events",  out("ev.json")};
    if (k) args.push_back("--k-nearest");
    const testing::CliRun r = run(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("events"), std::string::npos);
    const nlohmann::json p = nlohmann::json::parse(testing::read_text(out("p.json")));
    const nlohmann::json j = nlohmann::json::parse(testing::read_text(out("ev.json")));
    EXPECT_EQ(p["k_nearest"], k);
    EXPECT_EQ(j["format"], "aerobatch-plan-events");
    EXPECT_EQ(j["version"], 1);
    EXPECT_EQ(j["planner"], "informed");
    EXPECT_EQ(j["k_nearest"], k);
    ASSERT_EQ(j["envs"].size(), 1u);
    const nlohmann::json& env = j["envs"][0];
    EXPECT_EQ(env["seed"], 3);
    EXPECT_TRUE(env["complete"].get<bool>());
    EXPECT_EQ(env["dropped"], 0);
    EXPECT_EQ(env["nodes"], p["nodes"]);
    EXPECT_EQ(env["rewires"], p["rewires"]);
    EXPECT_EQ(env["cost"], p["cost"]);
    std::map<std::string, int> count;
    double best = -1.0;
    std::vector<int> parent;  // replayed from the file alone
    for (const nlohmann::json& ev : env["events"]) {
      ++count[ev["type"].get<std::string>()];
      if (ev["type"] == "best") best = ev["cost"].get<double>();
      if (ev["type"] == "node") parent.push_back(ev["parent"].get<int>());
      if (ev["type"] == "rewire") {
        EXPECT_EQ(parent.at(ev["node"].get<size_t>()), ev["old_parent"].get<int>());
        parent.at(ev["node"].get<size_t>()) = ev["new_parent"].get<int>();
      }
    }
    EXPECT_EQ(env["final_tree"]["parent"].get<std::vector<int>>(), parent);
    EXPECT_EQ(env["final_tree"]["cost"].size(), parent.size());
    EXPECT_EQ(env["final_tree"]["pos"].size(), parent.size());
    EXPECT_EQ(int64_t(env["events"].size()), env["produced"].get<int64_t>());
    EXPECT_EQ(count["node"], p["nodes"].get<int>());
    EXPECT_EQ(count["rewire"], p["rewires"].get<int>());
    EXPECT_EQ(count["node"] - 1 + count["blocked"] + count["duplicate"], 400);
    ASSERT_TRUE(p["success"].get<bool>());
    EXPECT_EQ(best, p["cost"].get<double>());
    const nlohmann::json& root = env["events"][0];
    EXPECT_EQ(root["type"], "node");
    EXPECT_EQ(root["node"], 0);
    EXPECT_EQ(root["pos"], env["start"]);
  }
  // a small buffer: kept, dropped and said so
  const testing::CliRun r = run({"plan", "--map", "empty", "--planner", "rrtstar", "--seed", "1",
                                 "--iters", "200", "--backend", "cpu", "--events-capacity", "20",
                                 "--out", out("q.json"), "--events", out("ev2.json")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("dropped"), std::string::npos);
  const nlohmann::json j = nlohmann::json::parse(testing::read_text(out("ev2.json")));
  EXPECT_FALSE(j["envs"][0]["complete"].get<bool>());
  EXPECT_EQ(j["envs"][0]["events"].size(), 20u);
  EXPECT_EQ(j["envs"][0]["dropped"].get<int64_t>(), j["envs"][0]["produced"].get<int64_t>() - 20);
}

TEST_F(PlanEventsCli, BadInputIsOneLine) {
  const std::vector<std::string> base = {"plan", "--map",   "empty",      "--seed",
                                         "1",    "--iters", "50",         "--backend",
                                         "cpu",  "--out",   out("x.json")};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = base;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  expect_failure(with({"--planner", "rrt", "--k-nearest"}), "--k-nearest");
  expect_failure(with({"--planner", "rrtstar", "--k-nearest", "--k-scale", "1"}), "--k-scale");
  expect_failure(with({"--planner", "rrtstar", "--events", out("x.json")}), "--events");
  expect_failure(
      with({"--planner", "rrtstar", "--events", out("e.json"), "--events-capacity", "-3"}),
      "--events-capacity");
}

}  // namespace
}  // namespace aerobatch
