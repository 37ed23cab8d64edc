// Parsing of command-line values with errors that name the flag, the value and what is allowed.
// Values are taken as text and converted here, so every message has the same one-line form.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/esdf/grid.h"

namespace aerobatch::cli {

int64_t parse_int(const std::string& flag, const std::string& text, int64_t min_value,
                  int64_t max_value);
uint64_t parse_uint64(const std::string& flag, const std::string& text);
float parse_positive_float(const std::string& flag, const std::string& text);
GridShape parse_dims(const std::string& flag, const std::string& text);  // "NX,NY,NZ"

// The options given to `cmd` as "--name=value" words, in the order the command declares them,
// leaving out `leave_out` (options that do not change results: --backend, --quiet, --out...):
// what a partial output records as the inputs that made it (partial_output.h).
std::string options_text(const CLI::App& cmd, const std::vector<std::string>& leave_out);

// --out FILE.npy with FILE.json beside it: both writable, and not the same file.
void check_tensor_output(const std::string& npy_path);

}  // namespace aerobatch::cli
