#include "tools/cli/args.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <vector>

#include "envs/esdf.h"
#include "envs/world_export.h"
#include "host/atomic_file.h"
#include "host/error.h"

namespace aerobatch::cli {

std::string options_text(const CLI::App& cmd, const std::vector<std::string>& leave_out) {
  std::string text;
  for (const CLI::Option* opt : cmd.get_options()) {
    const std::string name = opt->get_name();
    if (opt->count() == 0 || name == "--help" ||
        std::find(leave_out.begin(), leave_out.end(), name) != leave_out.end())
      continue;
    for (const std::string& value : opt->results())
      text += (text.empty() ? "" : " ") + name + "=" + value;
  }
  return text;
}

int64_t parse_int(const std::string& flag, const std::string& text, int64_t min_value,
                  int64_t max_value) {
  const std::string allowed =
      "an integer in [" + std::to_string(min_value) + ", " + std::to_string(max_value) + "]";
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (!number_text_starts_well(text) || end != text.c_str() + text.size() || errno == ERANGE ||
      v < min_value || v > max_value)
    throw InputError(flag, quoted(text), allowed);
  return v;
}

uint64_t parse_uint64(const std::string& flag, const std::string& text) {
  errno = 0;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(text.c_str(), &end, 10);
  // a digit first: strtoull takes "-1" (and " -1") as 2^64 - 1
  if (text.empty() || !std::isdigit(static_cast<unsigned char>(text[0])) ||
      end != text.c_str() + text.size() || errno == ERANGE)
    throw InputError(flag, quoted(text), "an integer in [0, 18446744073709551615]");
  return v;
}

float parse_positive_float(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const float v = std::strtof(text.c_str(), &end);
  if (!number_text_starts_well(text) || end != text.c_str() + text.size() || !std::isfinite(v) ||
      !(v > 0.0f))
    throw InputError(flag, quoted(text), "a finite number > 0");
  return v;
}

GridShape parse_dims(const std::string& flag, const std::string& text) {
  std::vector<int64_t> parts;
  size_t start = 0;
  const std::string allowed =
      "NX,NY,NZ with each in [2, " + std::to_string(kMaxGridEdge) + "] (voxels)";
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    const std::string part =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    errno = 0;
    char* end = nullptr;
    const long long v = std::strtoll(part.c_str(), &end, 10);
    if (!number_text_starts_well(part) || end != part.c_str() + part.size() || errno == ERANGE ||
        v < 2 || v > kMaxGridEdge)
      throw InputError(flag, quoted(text), allowed);
    parts.push_back(v);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (parts.size() != 3) throw InputError(flag, quoted(text), allowed);
  return GridShape{int32_t(parts[0]), int32_t(parts[1]), int32_t(parts[2])};
}

void check_tensor_output(const std::string& npy_path) {
  check_writable_output("--out", npy_path);
  // FILE.json would be both outputs: the metadata would overwrite the tensor
  if (metadata_path_for(npy_path) == npy_path)
    throw InputError("--out", quoted(npy_path),
                     "a path not ending in .json (FILE.npy; FILE.json is written beside it)");
  check_writable_output("--out", metadata_path_for(npy_path));
}

}  // namespace aerobatch::cli
