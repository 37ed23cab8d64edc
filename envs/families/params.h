// Named family parameters, for the CLI's --param NAME=VALUE and for --help: one table holds each
// parameter's family, range, default and meaning.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "envs/families/world_spec.h"

namespace aerobatch {

const char* family_name(Family f);
// Parses a family name; throws InputError("--family", name, the list) otherwise.
Family parse_family(const std::string& name);

struct ParamInfo {
  std::string name;
  float default_value;
  float min_value, max_value;  // inclusive
  std::string meaning;
};

// The parameters `family` accepts (clearance included, which every family has).
std::vector<ParamInfo> family_params(Family family);

// The values `spec` has for its family's parameters, in table order.
std::vector<std::pair<std::string, float>> family_param_values(const WorldSpec& spec);

// Sets parameter `name` of spec.family from text. Throws InputError("--param NAME", value, range)
// for an unknown name (listing the known ones), a malformed number or a value out of range.
void set_family_param(WorldSpec& spec, const std::string& name, const std::string& value);

// "NAME=VALUE" form of set_family_param.
void set_family_param(WorldSpec& spec, const std::string& assignment);

}  // namespace aerobatch
