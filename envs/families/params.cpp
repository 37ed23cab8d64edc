#include "envs/families/params.h"

#include <cmath>
#include <cstdlib>
#include <functional>

#include "host/error.h"

namespace aerobatch {

namespace {

struct ParamDef {
  Family family;  // kEmpty here with `any` set means: every family
  bool any;
  const char* name;
  float min_value, max_value;
  const char* meaning;
  std::function<float&(WorldSpec&)> field;
};

const std::vector<ParamDef>& param_table() {
  static const std::vector<ParamDef> table = {
      {Family::kEmpty, true, "clearance", 0.0f, 10.0f, "free radius around start and goal (m)",
       [](WorldSpec& w) -> float& { return w.clearance_m; }},
      {Family::kForest, false, "spacing", 0.5f, 100.0f,
       "cell spacing (m); prototype sparse 6.0, dense 3.5",
       [](WorldSpec& w) -> float& { return w.forest.spacing_m; }},
      {Family::kForest, false, "first_x", 0.0f, 1000.0f,
       "first cell centre x from the low corner (m)",
       [](WorldSpec& w) -> float& { return w.forest.first_x_m; }},
      {Family::kForest, false, "first_y", 0.0f, 1000.0f,
       "first cell centre y from the low corner (m)",
       [](WorldSpec& w) -> float& { return w.forest.first_y_m; }},
      {Family::kForest, false, "margin", 0.0f, 1000.0f,
       "no cell centre past the high corner minus this (m)",
       [](WorldSpec& w) -> float& { return w.forest.margin_m; }},
      {Family::kForest, false, "jitter", 0.0f, 100.0f,
       "uniform +- jitter of each centre in x and y (m)",
       [](WorldSpec& w) -> float& { return w.forest.jitter_m; }},
      {Family::kForest, false, "radius_min", 0.0f, 100.0f, "smallest cylinder radius (m)",
       [](WorldSpec& w) -> float& { return w.forest.radius_min_m; }},
      {Family::kForest, false, "radius_max", 0.0f, 100.0f, "largest cylinder radius (m)",
       [](WorldSpec& w) -> float& { return w.forest.radius_max_m; }},
      {Family::kForest, false, "height", 0.0f, 10000.0f,
       "cylinder height above the low z corner (m)",
       [](WorldSpec& w) -> float& { return w.forest.height_m; }},
      {Family::kWindow, false, "wall_thickness", 0.0f, 100.0f, "wall thickness along x (m)",
       [](WorldSpec& w) -> float& { return w.window.wall_thickness_m; }},
      {Family::kWindow, false, "window_half", 0.0f, 1000.0f, "half the window's side (m)",
       [](WorldSpec& w) -> float& { return w.window.window_half_m; }},
      {Family::kWindow, false, "jitter_y", 0.0f, 1000.0f, "window centre +- jitter in y (m)",
       [](WorldSpec& w) -> float& { return w.window.jitter_y_m; }},
      {Family::kWindow, false, "jitter_z", 0.0f, 1000.0f, "window centre +- jitter in z (m)",
       [](WorldSpec& w) -> float& { return w.window.jitter_z_m; }},
      {Family::kBoxes, false, "block", 0.5f, 1000.0f, "side of a city block (m)",
       [](WorldSpec& w) -> float& { return w.boxes.block_m; }},
      {Family::kBoxes, false, "street", 0.5f, 1000.0f, "street width (m)",
       [](WorldSpec& w) -> float& { return w.boxes.street_m; }},
      {Family::kBoxes, false, "fill", 0.0f, 1.0f, "probability that a block is built",
       [](WorldSpec& w) -> float& { return w.boxes.fill; }},
      {Family::kBoxes, false, "setback_max", 0.0f, 1000.0f,
       "largest setback of a building side (m)",
       [](WorldSpec& w) -> float& { return w.boxes.setback_max_m; }},
      {Family::kBoxes, false, "height_min", 0.0f, 10000.0f, "lowest building (m)",
       [](WorldSpec& w) -> float& { return w.boxes.height_min_m; }},
      {Family::kBoxes, false, "height_max", 0.0f, 10000.0f, "highest building (m)",
       [](WorldSpec& w) -> float& { return w.boxes.height_max_m; }},
      {Family::kMaze, false, "cell", 0.5f, 1000.0f, "side of a maze cell (m)",
       [](WorldSpec& w) -> float& { return w.maze.cell_m; }},
      {Family::kMaze, false, "wall", 0.0f, 1000.0f, "wall thickness (m)",
       [](WorldSpec& w) -> float& { return w.maze.wall_m; }},
  };
  return table;
}

bool applies(const ParamDef& d, Family f) { return d.any || d.family == f; }

}  // namespace

const char* family_name(Family f) {
  switch (f) {
    case Family::kEmpty: return "empty";
    case Family::kForest: return "forest";
    case Family::kWindow: return "window";
    case Family::kBoxes: return "boxes";
    case Family::kMaze: return "maze";
  }
  return "unknown";
}

Family parse_family(const std::string& name) {
  for (Family f : {Family::kEmpty, Family::kForest, Family::kWindow, Family::kBoxes, Family::kMaze})
    if (name == family_name(f)) return f;
  throw InputError("--family", quoted(name), "empty, forest, window, boxes or maze");
}

std::vector<ParamInfo> family_params(Family family) {
  WorldSpec defaults;
  std::vector<ParamInfo> out;
  for (const ParamDef& d : param_table())
    if (applies(d, family))
      out.push_back({d.name, d.field(defaults), d.min_value, d.max_value, d.meaning});
  return out;
}

std::vector<std::pair<std::string, float>> family_param_values(const WorldSpec& spec) {
  WorldSpec copy = spec;  // the table's accessors take a mutable spec
  std::vector<std::pair<std::string, float>> out;
  for (const ParamDef& d : param_table())
    if (applies(d, spec.family)) out.emplace_back(d.name, d.field(copy));
  return out;
}

void set_family_param(WorldSpec& spec, const std::string& name, const std::string& value) {
  std::string known;
  for (const ParamDef& d : param_table()) {
    if (!applies(d, spec.family)) continue;
    known += (known.empty() ? "" : ", ") + std::string(d.name);
    if (name != d.name) continue;
    char* end = nullptr;
    const float v = std::strtof(value.c_str(), &end);
    const std::string range =
        "a number in [" + number_text(d.min_value) + ", " + number_text(d.max_value) + "]";
    if (!number_text_starts_well(value) || end != value.c_str() + value.size() ||
        !std::isfinite(v) || v < d.min_value || v > d.max_value)
      throw InputError("--param " + name, quoted(value), range);
    d.field(spec) = v;
    return;
  }
  throw InputError("--param", quoted(name),
                   std::string("a parameter of family ") + family_name(spec.family) + ": " + known);
}

void set_family_param(WorldSpec& spec, const std::string& assignment) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError("--param", quoted(assignment), "NAME=VALUE");
  set_family_param(spec, assignment.substr(0, eq), assignment.substr(eq + 1));
}

}  // namespace aerobatch
