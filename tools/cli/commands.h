// The subcommands of the aerobatch program. Each add_* registers its options on `app` and sets
// the callback that runs it.
#pragma once

#include <CLI/CLI.hpp>
#include <chrono>

namespace aerobatch::cli {

void add_worlds_command(CLI::App& app);
void add_esdf_command(CLI::App& app);
void add_render_command(CLI::App& app);
void add_plan_command(CLI::App& app);
void add_sweep_command(CLI::App& app);
void add_track_command(CLI::App& app);

// Milliseconds since main() began (for the host-time fields of a sweep's summary).
double program_elapsed_ms();

// With AEROBATCH_TIMELINE set (to anything), prints "timeline: <program_elapsed_ms> ms <what>" to
// stderr: where a long command's wall time goes, exit included, beside what summary.json says.
void timeline(const char* what);

}  // namespace aerobatch::cli
