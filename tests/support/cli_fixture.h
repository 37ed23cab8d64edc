// A fixture for tests that run the built aerobatch program: a private folder per test with in/
// (inputs), out/ (where outputs go) and log/ (captured streams), a runner, and the project's
// failure contract for bad input. The including test target defines AEROBATCH_CLI_PATH.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#ifndef AEROBATCH_CLI_PATH
#error "AEROBATCH_CLI_PATH must name the built aerobatch program"
#endif

namespace aerobatch::testing {

inline std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct CliRun {
  int exit_code = -1;
  std::string out, err, command;
};

class CliFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    root_ = std::filesystem::path(::testing::TempDir()) /
            ("aerobatch_cli_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" +
             std::to_string(long(getpid())));
    std::filesystem::remove_all(root_);
    for (const char* sub : {"in", "out", "log"}) std::filesystem::create_directories(root_ / sub);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(root_, ec);
  }

  std::string in(const std::string& name) const { return (root_ / "in" / name).string(); }
  std::string out(const std::string& name) const { return (root_ / "out" / name).string(); }

  CliRun run(const std::vector<std::string>& args) const {
    std::string command = shell_quote(AEROBATCH_CLI_PATH);
    for (const std::string& a : args) command += " " + shell_quote(a);
    return run_command(command, "");
  }

  // Runs a shell command line, its stdout and stderr caught in log/<prefix>stdout.txt and
  // log/<prefix>stderr.txt.
  CliRun run_command(const std::string& command, const std::string& prefix) const {
    CliRun r;
    r.command = command;
    const auto o = root_ / "log" / (prefix + "stdout.txt"),
               e = root_ / "log" / (prefix + "stderr.txt");
    const int status = std::system(
        (r.command + " >" + shell_quote(o.string()) + " 2>" + shell_quote(e.string())).c_str());
    r.exit_code = (status != -1 && WIFEXITED(status)) ? WEXITSTATUS(status) : -1;
    r.out = read_text(o);
    r.err = read_text(e);
    return r;
  }

  std::vector<std::string> entries(const std::string& sub) const {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(root_ / sub))
      names.push_back(e.path().filename().string());
    return names;
  }

  // The failure contract: a normal non-zero exit, exactly one stderr line starting "error:" that
  // names `names`, nothing in out/ and no temporary anywhere. Then out/ is emptied.
  CliRun expect_failure(const std::vector<std::string>& args, const std::string& names) {
    const CliRun r = run(args);
    SCOPED_TRACE(r.command);
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.exit_code, -1) << "did not exit normally";
    EXPECT_EQ(r.err.rfind("error:", 0), 0u) << "stderr: " << r.err;
    EXPECT_FALSE(r.err.empty());
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "stderr is not exactly one line: " << r.err;
    EXPECT_NE(r.err.find(names), std::string::npos)
        << "stderr does not name " << names << ": " << r.err;
    for (const std::string sub : {"out", "in"})
      for (const std::string& name : entries(sub)) {
        EXPECT_EQ(name.find(".tmp-"), std::string::npos) << sub << "/" << name << " left behind";
        if (sub == "out") ADD_FAILURE() << "out/" << name << " left behind";
      }
    for (const auto& e : std::filesystem::directory_iterator(root_ / "out"))
      std::filesystem::remove_all(e.path());
    return r;
  }

  std::filesystem::path root_;
};

}  // namespace aerobatch::testing
