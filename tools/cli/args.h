// Parsing of command-line values with errors that name the flag, the value and what is allowed.
// Values are taken as text and converted here, so every message has the same one-line form.
#pragma once

#include <cstdint>
#include <string>

#include "kernels/esdf/grid.h"

namespace aerobatch::cli {

int64_t parse_int(const std::string& flag, const std::string& text, int64_t min_value,
                  int64_t max_value);
uint64_t parse_uint64(const std::string& flag, const std::string& text);
float parse_positive_float(const std::string& flag, const std::string& text);
GridShape parse_dims(const std::string& flag, const std::string& text);  // "NX,NY,NZ"

// --out FILE.npy with FILE.json beside it: both writable, and not the same file.
void check_tensor_output(const std::string& npy_path);

}  // namespace aerobatch::cli
