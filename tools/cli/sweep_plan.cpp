#include "tools/cli/sweep_plan.h"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "envs/families/params.h"
#include "envs/world_batch.h"
#include "host/error.h"
#include "host/memory.h"
#include "tools/cli/args.h"
#include "tools/cli/plan_json.h"

namespace aerobatch::cli {

namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t c = s.find(sep, start);
    out.push_back(s.substr(start, c == std::string::npos ? std::string::npos : c - start));
    if (c == std::string::npos) break;
    start = c + 1;
  }
  return out;
}

std::string join(const std::vector<std::string>& parts, const std::string& sep) {
  std::string out;
  for (size_t i = 0; i < parts.size(); ++i) out += (i ? sep : "") + parts[i];
  return out;
}

// The largest family count one map may ask for: a cell is one batch.
constexpr int64_t kMaxFamilyWorlds = 1 << 20;

SweepMap parse_map(const std::string& text, const std::string& field) {
  SweepMap m;
  const size_t colon = text.find(':');
  if (colon == std::string::npos) {
    m.named = parse_named_map(text, field);
    m.name = named_map_name(m.named);
    return m;
  }
  const std::string family = text.substr(0, colon), count = text.substr(colon + 1);
  const std::string allowed =
      "a named map (empty, forest_sparse, forest_dense, window) or FAMILY:COUNT with FAMILY one "
      "of empty, forest, window, boxes, maze and COUNT in [1, " +
      std::to_string(kMaxFamilyWorlds) + "]";
  m.is_family = true;
  try {
    m.family = parse_family(family);
  } catch (const InputError&) {
    throw InputError(field, aerobatch::quoted(text), allowed);
  }
  try {
    m.worlds = parse_int(field, count, 1, kMaxFamilyWorlds);
  } catch (const InputError&) {
    throw InputError(field, aerobatch::quoted(text), allowed);
  }
  m.name = std::string(family_name(m.family)) + ":" + std::to_string(m.worlds);
  return m;
}

// A config value as the text its flag would hold.
std::string config_text(const std::string& key, const nlohmann::json& v, const std::string& path) {
  const std::string field = key + " in " + path;
  auto list = [&](const char* what) {
    if (v.is_string()) return v.get<std::string>();
    std::vector<std::string> parts;
    if (v.is_array() && !v.empty())
      for (const auto& e : v) {
        if (!e.is_string()) throw InputError(field, v.dump(), what);
        parts.push_back(e.get<std::string>());
      }
    if (parts.empty()) throw InputError(field, v.dump(), what);
    return join(parts, ",");
  };
  auto scalar = [&](const char* what) {
    if (v.is_string()) return v.get<std::string>();
    if (v.is_number_unsigned()) return std::to_string(v.get<uint64_t>());
    if (v.is_number_integer()) return std::to_string(v.get<int64_t>());
    if (v.is_number_float()) return v.dump();
    throw InputError(field, v.dump(), what);
  };
  if (key == "maps") return list("a string \"empty,forest:64\" or a list of map names");
  if (key == "planners") return list("a string \"rrt,rrtstar\" or a list of planner names");
  if (key == "seeds") {
    if (v.is_array() && v.size() == 2 && v[0].is_number_unsigned() && v[1].is_number_unsigned())
      return std::to_string(v[0].get<uint64_t>()) + ":" + std::to_string(v[1].get<uint64_t>());
    if (v.is_string()) return v.get<std::string>();
    throw InputError(field, v.dump(), "\"FIRST:END\" or [FIRST, END] (integers >= 0)");
  }
  if (key == "backend" || key == "out" || key == "near") {
    if (!v.is_string()) throw InputError(field, v.dump(), "a string");
    return v.get<std::string>();
  }
  return scalar("a number or a string");
}

}  // namespace

const std::vector<std::string>& sweep_config_keys() {
  static const std::vector<std::string> keys = {"maps",   "planners", "seeds",      "iters",
                                                "margin", "backend",  "world_seed", "out",
                                                "near",   "k_scale"};
  return keys;
}

void apply_sweep_config(SweepArgs& args, const std::string& text, const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InputError("--config", aerobatch::quoted(path),
                     std::string("a JSON object (") + e.what() + ")");
  }
  if (!j.is_object()) throw InputError("--config", aerobatch::quoted(path), "a JSON object");
  const std::vector<std::string>& keys = sweep_config_keys();
  for (const auto& kv : j.items())
    if (std::find(keys.begin(), keys.end(), kv.key()) == keys.end())
      throw InputError("key in " + path, aerobatch::quoted(kv.key()), join(keys, ", "));
  std::string* fields[] = {&args.maps,   &args.planners, &args.seeds,      &args.iters,
                           &args.margin, &args.backend,  &args.world_seed, &args.out,
                           &args.near,   &args.k_scale};
  static_assert(sizeof fields / sizeof fields[0] == 10, "one field per key of sweep_config_keys");
  for (size_t i = 0; i < keys.size(); ++i) {
    if (!j.contains(keys[i]) || args.given.count(keys[i])) continue;  // the flag wins
    *fields[i] = config_text(keys[i], j.at(keys[i]), path);
    args.from_config.insert(keys[i]);
  }
}

std::vector<SweepCell> SweepPlan::cells() const {
  std::vector<SweepCell> list;
  for (size_t m = 0; m < maps.size(); ++m)
    for (PlannerKind k : planners) list.push_back({m, k, maps[m].worlds * int64_t(seed_count())});
  return list;
}

RunKey SweepPlan::key_of(const SweepCell& c, int64_t run) const {
  return RunKey{maps[c.map].name, planner_name(c.planner), world_of(run), seed_of(run)};
}

WorldSpec SweepPlan::world_spec(const SweepMap& m) const {
  WorldSpec spec;
  spec.family = m.family;
  spec.seed = world_seed;
  return spec;
}

SweepPlan make_sweep_plan(const SweepArgs& a, int ranks) {
  // a value from the config file is named by its key and file, a flag by the flag
  auto field = [&](const std::string& key) {
    if (a.from_config.count(key)) return key + " in " + a.config;
    std::string flag = "--" + key;
    std::replace(flag.begin(), flag.end(), '_', '-');
    return flag;
  };
  SweepPlan p;
  for (const std::string& m : split(a.maps, ',')) p.maps.push_back(parse_map(m, field("maps")));
  for (size_t i = 0; i < p.maps.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (p.maps[i].name == p.maps[j].name)
        throw InputError(field("maps"), aerobatch::quoted(a.maps), "each map at most once");
  for (const std::string& k : split(a.planners, ','))
    p.planners.push_back(parse_planner(k, field("planners")));
  for (size_t i = 0; i < p.planners.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (p.planners[i] == p.planners[j])
        throw InputError(field("planners"), aerobatch::quoted(a.planners),
                         "each planner at most once");
  const size_t colon = a.seeds.find(':');
  if (colon == std::string::npos)
    throw InputError(field("seeds"), aerobatch::quoted(a.seeds),
                     "FIRST:END (seeds FIRST..END-1, FIRST < END)");
  p.seed_first = parse_uint64(field("seeds"), a.seeds.substr(0, colon));
  p.seed_end = parse_uint64(field("seeds"), a.seeds.substr(colon + 1));
  if (!(p.seed_first < p.seed_end) || p.seed_end - p.seed_first > 1000000)
    throw InputError(field("seeds"), aerobatch::quoted(a.seeds),
                     "FIRST:END with FIRST < END and at most 1000000 seeds");
  p.seeds_text = a.seeds;
  p.iters_text = a.iters;
  p.base.iterations = int32_t(parse_int(field("iters"), a.iters, 1, 1000000));
  p.base.margin_m = parse_nonnegative_float(field("margin"), a.margin);
  if (a.near != "ball" && a.near != "k-nearest")
    throw InputError(field("near"), aerobatch::quoted(a.near), "ball or k-nearest");
  p.base.k_nearest = a.near == "k-nearest";
  // as the planner checks it (planners/rrt.cpp), named by the flag or the key
  try {
    p.base.k_scale = parse_nonnegative_float(field("k_scale"), a.k_scale);
  } catch (const InputError&) {
    p.base.k_scale = 0.0f;  // not a number: refused below with the range
  }
  if (!(p.base.k_scale > 1.0f && p.base.k_scale <= 1000.0f))
    throw InputError(field("k_scale"), aerobatch::quoted(a.k_scale), "> 1 and <= 1000");
  p.world_seed = parse_uint64(field("world_seed"), a.world_seed);
  p.backend = parse_backend(a.backend);
  p.out = a.out;
  p.resume = a.resume;
  p.quiet = a.quiet;
  p.progress = a.progress;
  if (a.batch != "auto" && a.batch != "cell" && a.batch != "map")
    throw InputError("--batch", aerobatch::quoted(a.batch), "auto, cell or map");
  p.fuse_maps = a.batch == "map" || (a.batch == "auto" && p.backend == Backend::kCuda);
  if (a.overlap != "auto" && a.overlap != "on" && a.overlap != "off")
    throw InputError("--overlap", aerobatch::quoted(a.overlap), "auto, on or off");
  p.plan_ahead = a.overlap == "on" || (a.overlap == "auto" && p.backend == Backend::kCuda);

  // each cell is one batch (per rank): refuse before any output exists
  int64_t most_worlds = 1;
  for (const SweepMap& m : p.maps) most_worlds = std::max(most_worlds, m.worlds);
  const int64_t most_runs = most_worlds * int64_t(p.seed_count());
  const int64_t per_rank = (most_runs + ranks - 1) / ranks;
  const std::string request = "--seeds " + a.seeds + " --iters " + a.iters;
  if (most_worlds == 1) {
    // a map's cells in one batch: every planner's share at once
    const int64_t per_batch = p.fuse_maps ? per_rank * int64_t(p.planners.size()) : per_rank;
    require_memory(p.backend, plan_batch_bytes(per_batch, p.base, "--seeds", request), "--seeds",
                   request);
  } else {
    const std::string req = "--maps " + a.maps + " " + request;
    // a rank's share of a cell can straddle one more world than its share of the worlds
    const uint64_t world_bytes =
        checked_mul(uint64_t((most_worlds + ranks - 1) / ranks + 1),
                    WorldBatch::bytes_per_world(WorldSpec().shape), "--maps", req);
    require_memory(p.backend, world_bytes + plan_batch_bytes(per_rank, p.base, "--maps", req),
                   "--maps", req);
  }
  if (p.out.empty()) throw InputError("--out", aerobatch::quoted(p.out), "a folder path");
  return p;
}

}  // namespace aerobatch::cli
