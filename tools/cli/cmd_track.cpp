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
#include "tools/cli/commands.h"

namespace aerobatch::cli {

namespace {

constexpr int64_t kMaxSteps = 10000000;
constexpr int64_t kMaxEnvs = 10000000;

struct TrackArgs {
  std::string vehicle, trajectory, integrator = "rk4", backend = "auto", out, duration, dt;
  std::string count, seed = "0";  // count: 1, or the trajectories of FILE.json
  bool quiet = false;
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
std::vector<MinSnapTrajectory> load_trajectories(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("--trajectory", quoted(path), "figure8, helix or a readable FILE.json");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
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

void run_track(const TrackArgs& a) {
  const VehiclePreset v = vehicle_preset(a.vehicle, "--vehicle");
  dyn::Integrator integ;
  if (a.integrator == "rk4")
    integ = dyn::Integrator::kRk4;
  else if (a.integrator == "euler")
    integ = dyn::Integrator::kEuler;
  else
    throw InputError("--integrator", a.integrator, "rk4, euler");
  const double duration = parse_positive_float("--duration", a.duration);
  const double dt = parse_positive_float("--dt", a.dt);
  const double tau = v.params.tau_motor;
  // stability of the motor lag: RK4 dt < 2.785 tau; forward Euler dt < 2 tau (both strict)
  const double bound = integ == dyn::Integrator::kRk4 ? 2.785 * tau : 2.0 * tau;
  if (!(dt < bound))
    throw InputError("--dt", a.dt,
                     "0 < dt < " + fmt(bound) + " s (" + a.integrator + " with tau_motor " +
                         fmt(tau) + " s of " + a.vehicle + ")");
  const double steps_d = std::ceil(duration / dt - 1e-9);
  if (!(steps_d <= double(kMaxSteps)))
    throw InputError("--duration", a.duration,
                     "duration / dt <= " + std::to_string(kMaxSteps) + " steps");
  const int64_t steps = int64_t(steps_d);
  int64_t count = a.count.empty() ? 1 : parse_int("--count", a.count, 1, kMaxEnvs);
  const uint64_t seed = parse_uint64("--seed", a.seed);
  const Backend backend = parse_backend(a.backend);
  check_writable_output("--out", a.out);

  AnalyticReference analytic;
  std::vector<MinSnapTrajectory> snaps;
  const bool is_analytic = a.trajectory == "figure8" || a.trajectory == "helix";
  if (is_analytic) {
    analytic.kind = a.trajectory;
  } else {
    snaps = load_trajectories(a.trajectory);
    if (snaps.size() > 1) {
      // one per env: the count is the list's, and a --count that says otherwise is refused
      if (!a.count.empty() && count != int64_t(snaps.size()))
        throw InputError("--count", a.count,
                         "the number of trajectories in " + a.trajectory + " (" +
                             std::to_string(snaps.size()) + "), or no --count");
      count = int64_t(snaps.size());
    }
  }
  auto ref_at = [&](double t) { return is_analytic ? analytic.flat(t) : snaps[0].flat(t); };

  QuadBatch batch(backend, batch_params(v.params, count, count > 1, Randomization{}, seed));
  // waypoint files: each env's own trajectory (or the one of the file), evaluated in the step
  std::unique_ptr<TrajectoryBatch> refs;
  if (!is_analytic) {
    std::vector<int64_t> which(size_t(count), 0);
    if (snaps.size() > 1)
      for (int64_t i = 0; i < count; ++i) which[size_t(i)] = i;
    refs = std::make_unique<TrajectoryBatch>(backend, snaps, which);
    std::vector<dyn::V3<float>> starts;
    for (int64_t i = 0; i < count; ++i) {
      const dyn::FlatOutput<double> s0 = snaps[size_t(which[size_t(i)])].flat(0.0);
      starts.push_back(dyn::v3(float(s0.p.x), float(s0.p.y), float(s0.p.z)));
    }
    batch.reset_hover(starts);
  } else {
    const dyn::FlatOutput<double> f0 = ref_at(0.0);
    batch.reset_hover(dyn::v3(float(f0.p.x), float(f0.p.y), float(f0.p.z)));
  }
  const dyn::Se3Gains<float> gains = float_gains(v.gains);

  nlohmann::json t = nlohmann::json::array(), pos = nlohmann::json::array(),
                 refp = nlohmann::json::array(), vel = nlohmann::json::array(),
                 quat = nlohmann::json::array(), rotor = nlohmann::json::array();
  for (int64_t k = 0; k < steps; ++k) {
    const double time = double(k) * dt;
    const dyn::FlatOutput<double> r = ref_at(time);
    const dyn::QuadState<float> s = batch.env_state(0);
    t.push_back(time);
    pos.push_back({s.p.x, s.p.y, s.p.z});
    refp.push_back({r.p.x, r.p.y, r.p.z});
    vel.push_back({s.v.x, s.v.y, s.v.z});
    quat.push_back({s.q.w, s.q.x, s.q.y, s.q.z});
    rotor.push_back({s.w[0], s.w[1], s.w[2], s.w[3]});
    if (refs)
      batch.step_tracking(*refs, float(time), gains, float(dt), 1, integ);
    else
      batch.step_controlled(cast_flat<float>(r), gains, float(dt), 1, integ);
  }
  const std::vector<float> emax = batch.error_max(), esq = batch.error_sq_sum();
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
                        {"dt", dt},
                        {"duration", duration},
                        {"steps", steps},
                        {"count", count},
                        {"seed", seed},
                        {"randomized", count > 1},
                        {"backend", backend_name(backend)},
                        {"t", t},
                        {"position", pos},
                        {"reference_position", refp},
                        {"velocity", vel},
                        {"quaternion", quat},
                        {"rotor_speed", rotor},
                        {"tracking_error",
                         {{"max_per_env", per_max},
                          {"rms_per_env", per_rms},
                          {"max_all", all_max},
                          {"rms_all", all_rms},
                          {"finite", finite}}}};
  AtomicFileSet files;
  {
    std::ofstream f(files.temp_path_for(a.out));
    f << out.dump() << "\n";
    if (!f) throw std::runtime_error("could not write " + a.out);
  }
  files.commit();
  if (!a.quiet)
    std::printf(
        "flew %lld %s for %g s (%lld steps of %g s, %s) on %s: position error max %.4f m, "
        "rms %.4f m; wrote %s\n",
        static_cast<long long>(count), a.vehicle.c_str(), duration, static_cast<long long>(steps),
        dt, a.integrator.c_str(), backend_name(backend), all_max, all_rms, a.out.c_str());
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
  cmd->callback([args] { run_track(*args); });
}

}  // namespace aerobatch::cli
