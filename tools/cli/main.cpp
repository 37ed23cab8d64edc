// aerobatch: one program, one subcommand per job. Every failure prints one line that starts with
// "error:" and exits non-zero (2 for bad input, 1 for anything else); outputs are written under
// temporary names and renamed only when complete.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "host/error.h"
#include "tools/cli/commands.h"

namespace {
const std::chrono::steady_clock::time_point program_start = std::chrono::steady_clock::now();

std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}
}  // namespace

double aerobatch::cli::program_elapsed_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - program_start)
      .count();
}

void aerobatch::cli::timeline(const char* what) {
  static const bool on = std::getenv("AEROBATCH_TIMELINE") != nullptr;
  if (on) std::fprintf(stderr, "timeline: %10.1f ms %s\n", program_elapsed_ms(), what);
}

int main(int argc, char** argv) {
  // the last line of a timeline: what follows is the process's exit
  struct AtExit {
    ~AtExit() { aerobatch::cli::timeline("main returns"); }
  } at_exit;
  CLI::App app{"aerobatch: GPU-batched worlds, distance fields and planning for quadrotors"};
  app.require_subcommand(1);
  aerobatch::cli::add_worlds_command(app);
  aerobatch::cli::add_esdf_command(app);
  aerobatch::cli::add_render_command(app);
  aerobatch::cli::add_plan_command(app);
  aerobatch::cli::add_sweep_command(app);
  aerobatch::cli::add_track_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help (exit code 0) prints the selected subcommand's help through CLI11
    if (e.get_exit_code() == 0) return app.exit(e);
    std::fprintf(stderr, "error: %s\n", one_line(e.what()).c_str());
    return 2;
  } catch (const aerobatch::InputError& e) {
    std::fprintf(stderr, "error: %s\n", one_line(e.what()).c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", one_line(e.what()).c_str());
    return 1;
  }
  return 0;
}
