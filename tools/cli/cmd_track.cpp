// aerobatch track: fly N quadrotors (domain-randomised when --count > 1) along a reference
// (figure8, helix, or minimum-snap through the waypoints of FILE.json, one trajectory for all
// envs or one per env, evaluated inside the batched step) with SE(3) control,
// flatness feed-forward, the desaturating mixer and RK4/Euler dynamics with motor lag; write the
// log of env 0 and the tracking-error summary of all envs as JSON.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "envs/vehicles/quad_batch.h"
#include "envs/vehicles/trajectory_batch.h"
#include "envs/vehicles/vehicle.h"
#include "host/atomic_file.h"
#include "host/error.h"
#include "planners/trajectory/min_snap.h"
#include "planners/trajectory/reference.h"
#include "tools/cli/args.h"
#include "tools/cli/batch_mpi.h"
#include "tools/cli/commands.h"
#include "tools/cli/partial_output.h"

namespace aerobatch::cli {

namespace {

constexpr int64_t kMaxSteps = 10000000;
constexpr int64_t kMaxEnvs = 10000000;

struct TrackArgs {
  std::string vehicle, trajectory, integrator = "rk4", backend = "auto", out, duration, dt;
  std::string count, seed = "0";  // count: 1, or the trajectories of FILE.json
  bool quiet = false, resume = false;
  std::string inputs;  // the options that decide the results (a partial output records them)
};

std::string fmt(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

// One trajectory from {"waypoints": [[x,y,z], ...], "yaw": [...]}; `where` names it in errors.
MinSnapTrajectory trajectory_from_json(const nlohmann::json& j, const std::string& path,
                                       const std::string& where) {
  const std::string allowed =
      where +
      " as {\"waypoints\": [[x,y,z], ...] (>= 2 finite points), \"yaw\": [...] "
      "optional, one per waypoint}";
  if (!j.is_object() || !j.contains("waypoints") || !j["waypoints"].is_array() ||
      j["waypoints"].size() < 2)
    throw InputError("--trajectory", quoted(path), allowed);
  std::vector<std::array<double, 3>> wp;
  for (const auto& p : j["waypoints"]) {
    if (!p.is_array() || p.size() != 3) throw InputError("--trajectory", quoted(path), allowed);
    std::array<double, 3> q{};
    for (size_t a = 0; a < 3; ++a) {
      if (!p[a].is_number() || !std::isfinite(p[a].get<double>()))
        throw InputError("--trajectory", quoted(path), allowed);
      q[a] = p[a].get<double>();
    }
    wp.push_back(q);
  }
  std::vector<double> yaw;
  if (j.contains("yaw")) {
    if (!j["yaw"].is_array() || j["yaw"].size() != wp.size())
      throw InputError("--trajectory", quoted(path), allowed);
    for (const auto& y : j["yaw"]) {
      if (!y.is_number() || !std::isfinite(y.get<double>()) || std::fabs(y.get<double>()) > 1e5)
        throw InputError("--trajectory", quoted(path), allowed + ", |yaw| <= 1e5 rad");
      yaw.push_back(y.get<double>());
    }
  }
  return min_snap_through(wp, yaw, 1.0, 1.0);  // 1 m/s, 1 m/s^2 allocation
}

// FILE.json: one trajectory for every env ({"waypoints": ...}), or one per env
// ({"trajectories": [{"waypoints": ...}, ...]}).
std::string read_trajectory_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("--trajectory", quoted(path), "figure8, helix or a readable FILE.json");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// `text` is the content of FILE.json (`path`, for the messages).
std::vector<MinSnapTrajectory> load_trajectories(const std::string& path, const std::string& text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception&) {
    throw InputError("--trajectory", quoted(path),
                     "valid JSON {\"waypoints\": [[x,y,z],...]} or {\"trajectories\": [...]}");
  }
  if (j.is_object() && j.contains("trajectories")) {
    const nlohmann::json& list = j["trajectories"];
    if (!list.is_array() || list.empty() || list.size() > size_t(kMaxEnvs))
      throw InputError(
          "--trajectory", quoted(path),
          "\"trajectories\" as a list of 1 to " + std::to_string(kMaxEnvs) + " waypoint objects");
    std::vector<MinSnapTrajectory> out;
    for (size_t i = 0; i < list.size(); ++i)
      out.push_back(trajectory_from_json(list[i], path, "trajectories[" + std::to_string(i) + "]"));
    return out;
  }
  return {trajectory_from_json(j, path, "the file")};
}

// Everything the command line says, checked, with the trajectories loaded.
struct TrackJob {
  VehiclePreset v;
  dyn::Integrator integ = dyn::Integrator::kRk4;
  double duration = 0, dt = 0;
  int64_t steps = 0, count = 1;
  uint64_t seed = 0;
  Backend backend = Backend::kCpu;
  bool is_analytic = true;
  AnalyticReference analytic;
  std::vector<MinSnapTrajectory> snaps;

  dyn::FlatOutput<double> ref_at(double t) const {
    return is_analytic ? analytic.flat(t) : snaps[0].flat(t);
  }
};

// `file_text`: FILE.json's content when the caller has read it (ranks other than 0), else null.
// `check_output`: check --out (rank 0 and the single process).
TrackJob parse_track(const TrackArgs& a, const std::string* file_text, bool check_output) {
  TrackJob j;
  j.v = vehicle_preset(a.vehicle, "--vehicle");
  if (a.integrator == "rk4")
    j.integ = dyn::Integrator::kRk4;
  else if (a.integrator == "euler")
    j.integ = dyn::Integrator::kEuler;
  else
    throw InputError("--integrator", a.integrator, "rk4, euler");
  j.duration = parse_positive_float("--duration", a.duration);
  j.dt = parse_positive_float("--dt", a.dt);
  const double dt = j.dt;
  const double tau = j.v.params.tau_motor;
  // stability of the motor lag: RK4 dt < 2.785 tau; forward Euler dt < 2 tau (both strict)
  const double bound = j.integ == dyn::Integrator::kRk4 ? 2.785 * tau : 2.0 * tau;
  if (!(dt < bound))
    throw InputError("--dt", a.dt,
                     "0 < dt < " + fmt(bound) + " s (" + a.integrator + " with tau_motor " +
                         fmt(tau) + " s of " + a.vehicle + ")");
  const double steps_d = std::ceil(j.duration / dt - 1e-9);
  if (!(steps_d <= double(kMaxSteps)))
    throw InputError("--duration", a.duration,
                     "duration / dt <= " + std::to_string(kMaxSteps) + " steps");
  j.steps = int64_t(steps_d);
  j.count = a.count.empty() ? 1 : parse_int("--count", a.count, 1, kMaxEnvs);
  j.seed = parse_uint64("--seed", a.seed);
  j.backend = parse_backend(a.backend);
  if (check_output) check_writable_output("--out", a.out);

  j.is_analytic = a.trajectory == "figure8" || a.trajectory == "helix";
  if (j.is_analytic) {
    j.analytic.kind = a.trajectory;
  } else {
    j.snaps = load_trajectories(a.trajectory,
                                file_text ? *file_text : read_trajectory_file(a.trajectory));
    if (j.snaps.size() > 1) {
      // one per env: the count is the list's, and a --count that says otherwise is refused
      if (!a.count.empty() && j.count != int64_t(j.snaps.size()))
        throw InputError("--count", a.count,
                         "the number of trajectories in " + a.trajectory + " (" +
                             std::to_string(j.snaps.size()) + "), or no --count");
      j.count = int64_t(j.snaps.size());
    }
  }
  return j;
}

// One flight of envs `range` (of the job's count); the log of the range's first env when `log`.
struct Flight {
  nlohmann::json t = nlohmann::json::array(), pos = nlohmann::json::array(),
                 refp = nlohmann::json::array(), vel = nlohmann::json::array(),
                 quat = nlohmann::json::array(), rotor = nlohmann::json::array();
  std::vector<float> emax, esq;  // per env of the range
};

Flight fly(const TrackJob& j, EnvRange range, bool log) {
  Flight f;
  if (range.count == 0) return f;
  // each env's parameters depend on (seed, env) alone: a range is the same envs as in one batch
  std::vector<dyn::QuadParams<float>> params;
  const bool randomize = j.count > 1;
  for (int64_t i = range.first; i < range.end(); ++i)
    params.push_back(dyn::cast_params<float>(
        randomize ? randomized_params(j.v.params, Randomization{}, j.seed, i) : j.v.params));
  QuadBatch batch(j.backend, params);
  // waypoint files: each env's own trajectory (or the one of the file), evaluated in the step
  std::unique_ptr<TrajectoryBatch> refs;
  if (!j.is_analytic) {
    std::vector<int64_t> which(size_t(range.count), 0);
    if (j.snaps.size() > 1)
      for (int64_t i = 0; i < range.count; ++i) which[size_t(i)] = range.first + i;
    refs = std::make_unique<TrajectoryBatch>(j.backend, j.snaps, which);
    std::vector<dyn::V3<float>> starts;
    for (int64_t i = 0; i < range.count; ++i) {
      const dyn::FlatOutput<double> s0 = j.snaps[size_t(which[size_t(i)])].flat(0.0);
      starts.push_back(dyn::v3(float(s0.p.x), float(s0.p.y), float(s0.p.z)));
    }
    batch.reset_hover(starts);
  } else {
    const dyn::FlatOutput<double> f0 = j.ref_at(0.0);
    batch.reset_hover(dyn::v3(float(f0.p.x), float(f0.p.y), float(f0.p.z)));
  }
  const dyn::Se3Gains<float> gains = float_gains(j.v.gains);
  const double dt = j.dt;
  for (int64_t k = 0; k < j.steps; ++k) {
    const double time = double(k) * dt;
    const dyn::FlatOutput<double> r = j.ref_at(time);
    if (log) {
      const dyn::QuadState<float> s = batch.env_state(0);
      f.t.push_back(time);
      f.pos.push_back({s.p.x, s.p.y, s.p.z});
      f.refp.push_back({r.p.x, r.p.y, r.p.z});
      f.vel.push_back({s.v.x, s.v.y, s.v.z});
      f.quat.push_back({s.q.w, s.q.x, s.q.y, s.q.z});
      f.rotor.push_back({s.w[0], s.w[1], s.w[2], s.w[3]});
    }
    if (refs)
      batch.step_tracking(*refs, float(time), gains, float(dt), 1, j.integ);
    else
      batch.step_controlled(cast_flat<float>(r), gains, float(dt), 1, j.integ);
  }
  f.emax = batch.error_max();
  f.esq = batch.error_sq_sum();
  return f;
}

// The log (env 0's flight, every env's errors in `f`) to --out; prints the summary.
void write_track(const TrackArgs& a, const TrackJob& j, const Flight& f, int ranks) {
  const int64_t count = j.count, steps = j.steps;
  const std::vector<float>&emax = f.emax, &esq = f.esq;
  nlohmann::json per_max = nlohmann::json::array(), per_rms = nlohmann::json::array();
  double all_max = 0, all_sq = 0;
  bool finite = true;
  for (int64_t i = 0; i < count; ++i) {
    const double rms = std::sqrt(double(esq[size_t(i)]) / double(steps));
    per_max.push_back(emax[size_t(i)]);
    per_rms.push_back(rms);
    finite = finite && std::isfinite(rms);
    all_max = std::fmax(all_max, double(emax[size_t(i)]));
    all_sq += double(esq[size_t(i)]);
  }
  const double all_rms = std::sqrt(all_sq / (double(steps) * double(count)));
  nlohmann::json out = {{"vehicle", a.vehicle},
                        {"trajectory", a.trajectory},
                        {"integrator", a.integrator},
                        {"dt", j.dt},
                        {"duration", j.duration},
                        {"steps", steps},
                        {"count", count},
                        {"seed", j.seed},
                        {"randomized", count > 1},
                        {"backend", backend_name(j.backend)},
                        {"t", f.t},
                        {"position", f.pos},
                        {"reference_position", f.refp},
                        {"velocity", f.vel},
                        {"quaternion", f.quat},
                        {"rotor_speed", f.rotor},
                        {"tracking_error",
                         {{"max_per_env", per_max},
                          {"rms_per_env", per_rms},
                          {"max_all", all_max},
                          {"rms_all", all_rms},
                          {"finite", finite}}}};
  AtomicFileSet files;
  {
    std::ofstream file(files.temp_path_for(a.out));
    file << out.dump() << "\n";
    if (!file) throw std::runtime_error("could not write " + a.out);
  }
  files.commit();
  if (!a.quiet)
    std::printf(
        "flew %lld %s for %g s (%lld steps of %g s, %s) on %s%s: position error max %.4f m, "
        "rms %.4f m; wrote %s\n",
        static_cast<long long>(count), a.vehicle.c_str(), j.duration, static_cast<long long>(steps),
        j.dt, a.integrator.c_str(), backend_name(j.backend),
        ranks > 1 ? (" x " + std::to_string(ranks) + " MPI ranks").c_str() : "", all_max, all_rms,
        a.out.c_str());
}

void run_track(const TrackArgs& a) {
  const TrackJob j = parse_track(a, nullptr, true);
  write_track(a, j, fly(j, EnvRange{0, j.count}, true), 1);
}

// Env 0's log as a partial output's meta, and back.
std::string log_meta(const Flight& f) {
  return nlohmann::json{{"t", f.t},          {"position", f.pos},    {"reference_position", f.refp},
                        {"velocity", f.vel}, {"quaternion", f.quat}, {"rotor_speed", f.rotor}}
      .dump();
}

void log_from_meta(const std::string& meta, Flight& f) {
  nlohmann::json j = nlohmann::json::parse(meta);
  f.t = std::move(j["t"]);
  f.pos = std::move(j["position"]);
  f.refp = std::move(j["reference_position"]);
  f.vel = std::move(j["velocity"]);
  f.quat = std::move(j["quaternion"]);
  f.rotor = std::move(j["rotor_speed"]);
}

// Under mpirun -np R (R > 1), or with --resume: the vehicles to fly (all, or those the partial
// output lacks) in chunks over the ranks, each env's (max, squared sum) of the position error
// stored by rank 0 as the chunks arrive (partial_output.h), env 0's log with its chunk; once all
// are there, rank 0 writes the single process's file.
void run_track_ranks(const TrackArgs& a, const MpiRanks& ranks) {
  std::optional<TrackJob> job;
  std::optional<PartialOutput> partial;
  // rank 0 checks everything, reads FILE.json and opens the partial output; the others get the
  // count, the envs to fly and the file
  const std::optional<std::string> agreed = agree_on_inputs(ranks, [&] {
    job = parse_track(a, nullptr, true);
    const std::string text = job->is_analytic ? std::string() : read_trajectory_file(a.trajectory);
    partial.emplace(a.out, "--out", std::string(), job->count, 2,
                    a.inputs + (text.empty() ? "" : " trajectory_fnv1a=" + fnv1a_hex(text)),
                    a.resume);
    const std::string ranges = encode_ranges(partial->missing());
    return std::to_string(job->count) + " " + std::to_string(ranges.size()) + "\n" + ranges + text;
  });
  if (!agreed) return;
  const size_t nl = agreed->find('\n');
  std::istringstream sizes(agreed->substr(0, nl));
  int64_t count = 0;
  size_t ranges_bytes = 0;
  sizes >> count >> ranges_bytes;
  const std::vector<EnvRange> todo = decode_ranges(agreed->substr(nl + 1, ranges_bytes));
  std::string parse_error;
  if (ranks.rank() != 0) try {
      const std::string text = agreed->substr(nl + 1 + ranges_bytes);
      job = parse_track(a, &text, false);
    } catch (const std::exception& e) {
      parse_error = e.what();
    }
  const std::vector<RankFailure> failures = run_chunks(
      ranks, todo, 2,
      [&](EnvRange r) {
        if (!job) throw std::runtime_error(parse_error);
        const Flight f = fly(*job, r, r.first == 0);
        ShareResult res;
        for (int64_t i = 0; i < r.count; ++i) {
          res.data.push_back(f.emax[size_t(i)]);
          res.data.push_back(f.esq[size_t(i)]);
        }
        if (r.first == 0) res.meta = log_meta(f);
        return res;
      },
      [&](EnvRange r, const ShareResult& res) { partial->store(r, res.meta, res.data.data()); });
  if (ranks.rank() != 0) return;
  if (!failures.empty())
    throw_rank_failures(failures, count, partial->stored_envs(), partial->data_path());

  Flight all;  // env 0's log, then every env's errors
  log_from_meta(partial->stored().front().meta, all);
  std::vector<float> errors(size_t(count) * 2);
  partial->read({0, count}, errors.data());
  for (int64_t i = 0; i < count; ++i) {
    all.emax.push_back(errors[size_t(2 * i)]);
    all.esq.push_back(errors[size_t(2 * i + 1)]);
  }
  write_track(a, *job, all, ranks.size());
  partial->remove();
}

}  // namespace

void add_track_command(CLI::App& app) {
  auto args = std::make_shared<TrackArgs>();
  CLI::App* cmd = app.add_subcommand(
      "track", "fly quadrotors along a reference with SE(3) control and write a JSON log");
  cmd->add_option("--vehicle", args->vehicle, "crazyflie or hummingbird")->required();
  cmd->add_option("--trajectory", args->trajectory,
                  "figure8, helix, or FILE.json: {\"waypoints\": [[x,y,z],...], \"yaw\": [...]} "
                  "for all envs, or {\"trajectories\": [{\"waypoints\": ...}, ...]} one per env")
      ->required();
  cmd->add_option("--duration", args->duration, "seconds (> 0)")->required();
  cmd->add_option("--dt", args->dt, "control and integration step, s")->required();
  cmd->add_option("--count", args->count,
                  "number of vehicles (default 1, or one per trajectory of FILE.json; randomised "
                  "when > 1)");
  cmd->add_option("--seed", args->seed, "randomisation seed (default 0)");
  cmd->add_option("--integrator", args->integrator, "rk4 or euler (default rk4)");
  cmd->add_option("--backend", args->backend, "auto, cpu or cuda (default auto)");
  cmd->add_option("--out", args->out, "output LOG.json")->required();
  cmd->add_flag("--quiet", args->quiet, "print nothing on success");
  cmd->add_flag("--resume", args->resume,
                "complete the partial output (LOG.json.partial) that a failed MPI rank left, "
                "flying only the vehicles it lacks");
  cmd->callback([args, cmd] {
    // --backend stays in: the log names the backend it was flown on
    args->inputs = options_text(*cmd, {"--out", "--quiet", "--resume"});
    run_on_ranks([&](const MpiRanks& ranks) {
      if (ranks.size() > 1 || args->resume)
        run_track_ranks(*args, ranks);
      else
        run_track(*args);
    });
  });
}

}  // namespace aerobatch::cli
