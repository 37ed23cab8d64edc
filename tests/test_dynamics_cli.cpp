// aerobatch track: a short flight writes the documented log arrays and a finite error summary;
// bad input fails with one "error:" line naming the field and leaves nothing behind.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tests/support/cli_fixture.h"

namespace aerobatch::testing {
namespace {

class TrackCli : public CliFixture {};

TEST_F(TrackCli, WritesLogForFigureEight) {
  const CliRun r = run({"track", "--vehicle", "hummingbird", "--trajectory", "figure8",
                        "--duration", "2", "--dt", "0.004", "--count", "3", "--seed", "7",
                        "--backend", "cpu", "--out", out("log.json")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(out("log.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j["t"].size(), 500u);
  EXPECT_EQ(j["position"].size(), 500u);
  EXPECT_EQ(j["reference_position"][0].size(), 3u);
  EXPECT_EQ(j["velocity"][10].size(), 3u);
  EXPECT_EQ(j["quaternion"][10].size(), 4u);
  EXPECT_EQ(j["rotor_speed"][10].size(), 4u);
  EXPECT_EQ(j["tracking_error"]["max_per_env"].size(), 3u);
  EXPECT_TRUE(j["tracking_error"]["finite"].get<bool>());
  EXPECT_LT(j["tracking_error"]["max_all"].get<double>(), 1.0);
}

TEST_F(TrackCli, WritesLogForWaypointFile) {
  std::ofstream(in("wp.json"))
      << R"({"waypoints": [[0,0,1],[1,0,1.5],[1,1,1]], "yaw": [0, 0.5, 0]})";
  const CliRun r =
      run({"track", "--vehicle", "crazyflie", "--trajectory", in("wp.json"), "--duration", "1",
           "--dt", "0.005", "--integrator", "euler", "--out", out("log.json")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
}

TEST_F(TrackCli, FliesOneTrajectoryPerEnv) {
  std::ofstream(in("many.json")) << R"({"trajectories": [
      {"waypoints": [[0,0,1],[1,0,1.2]]},
      {"waypoints": [[5,5,2],[5,6,2],[6,6,2.5]], "yaw": [0, 1, 2]},
      {"waypoints": [[-3,1,1],[-3,0,1]]}]})";
  const CliRun r =
      run({"track", "--vehicle", "crazyflie", "--trajectory", in("many.json"), "--duration", "5",
           "--dt", "0.004", "--backend", "cpu", "--out", out("log.json")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream f(out("log.json"));
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["count"].get<int64_t>(), 3);
  ASSERT_EQ(j["tracking_error"]["max_per_env"].size(), 3u);
  for (const auto& e : j["tracking_error"]["max_per_env"]) EXPECT_LT(e.get<double>(), 0.15);
  // env 0's log follows env 0's own trajectory, which ends at (1, 0, 1.2)
  const nlohmann::json& last = j["position"].back();
  EXPECT_NEAR(last[0].get<double>(), 1.0, 0.05);
  EXPECT_NEAR(last[2].get<double>(), 1.2, 0.05);
  std::filesystem::remove(out("log.json"));
  // a --count that disagrees with the file is refused, naming it
  expect_failure({"track", "--vehicle", "crazyflie", "--trajectory", in("many.json"), "--duration",
                  "1", "--dt", "0.004", "--count", "2", "--out", out("x.json")},
                 "--count");
  std::ofstream(in("none.json")) << R"({"trajectories": []})";
  expect_failure({"track", "--vehicle", "crazyflie", "--trajectory", in("none.json"), "--duration",
                  "1", "--dt", "0.004", "--out", out("x.json")},
                 "--trajectory");
}

TEST_F(TrackCli, RefusesBadInput) {
  const std::string o = out("log.json");
  auto args = [&](const std::string& flag, const std::string& value) {
    std::vector<std::string> a{
        "track", "--vehicle", "crazyflie", "--trajectory", "figure8", "--duration",
        "1",     "--dt",      "0.002",     "--out",        o};
    bool found = false;
    for (size_t i = 0; i + 1 < a.size(); ++i)
      if (a[i] == flag) {
        a[i + 1] = value;
        found = true;
      }
    if (!found) {
      a.push_back(flag);
      a.push_back(value);
    }
    return a;
  };
  expect_failure(args("--dt", "0"), "--dt");
  expect_failure(args("--dt", "-1"), "--dt");
  expect_failure(args("--dt", "0.3"), "--dt");  // >= 2.785 * 0.072 for RK4
  {
    std::vector<std::string> a = args("--dt", "0.15");  // < 2.785 tau but >= 2 tau: Euler refuses
    a.push_back("--integrator");
    a.push_back("euler");
    expect_failure(a, "--dt");
  }
  expect_failure(args("--duration", "0"), "--duration");
  expect_failure(args("--duration", "1e12"), "--duration");
  expect_failure(args("--vehicle", "x500"), "--vehicle");
  expect_failure(args("--integrator", "midpoint"), "--integrator");
  expect_failure(args("--count", "0"), "--count");
  std::ofstream(in("bad.json")) << "{not json";
  expect_failure(args("--trajectory", in("bad.json")), "--trajectory");
  std::ofstream(in("short.json")) << R"({"waypoints": [[0,0,1]]})";
  expect_failure(args("--trajectory", in("short.json")), "--trajectory");
  expect_failure(args("--trajectory", in("missing.json")), "--trajectory");
}

}  // namespace
}  // namespace aerobatch::testing
