// The options that choose a batch of family worlds, shared by every subcommand that builds one
// (worlds, render): --family --count --seed --first --dims --resolution --param.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "envs/families/world_spec.h"

namespace aerobatch::cli {

struct WorldArgs {
  std::string family, count = "1", seed = "0", first = "0", dims = "80,80,24", resolution = "0.5";
  std::vector<std::string> params;
};

struct WorldSelection {
  WorldSpec spec;
  int64_t count = 0;
  uint64_t first = 0;
};

// Registers the options on `cmd`; `param_help` describes --param.
void add_world_options(CLI::App* cmd, WorldArgs& args, const std::string& param_help);

// Parses and validates them (InputError naming the flag on bad input).
WorldSelection parse_world_args(const WorldArgs& args);

}  // namespace aerobatch::cli
