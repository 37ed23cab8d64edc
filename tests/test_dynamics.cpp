// Quadrotor dynamics: rotor mixer round trip and desaturation priorities, hover equilibrium,
// observed order of RK4 and forward Euler (double precision), the differential-flatness round
// trip (open loop), batch invariance, run-to-run identity and CPU == CUDA bitwise.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "envs/vehicles/quad_batch.h"
#include "envs/vehicles/vehicle.h"
#include "kernels/dynamics/flatness.h"
#include "kernels/dynamics/mixer.h"
#include "kernels/dynamics/rigid_body.h"
#include "planners/trajectory/reference.h"
#include "tests/support/backends.h"

namespace aerobatch {
namespace {

using dyn::QuadParams;
using dyn::QuadState;

TEST(Mixer, ForwardOfInverseIsIdentityWhenUnsaturated) {
  for (const char* name : {"crazyflie", "hummingbird"}) {
    const QuadParams<double> P = vehicle_preset(name).params;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0.3, 0.9);
    for (int trial = 0; trial < 200; ++trial) {
      double w[4], w2[4];
      for (double& x : w) x = u(rng) * P.w_max;
      const dyn::Wrench<double> wr = dyn::mix_forward(P, w);
      const dyn::MixInfo info = dyn::mix_inverse(P, wr, w2);
      EXPECT_EQ(info.rp_scale, 1.0f);
      EXPECT_EQ(info.yaw_scale, 1.0f);
      for (int i = 0; i < 4; ++i) EXPECT_NEAR(w2[i], w[i], 1e-9 * P.w_max) << name;
    }
  }
}

TEST(Mixer, DesaturationYieldsYawFirstAndKeepsThrust) {
  const QuadParams<double> P = vehicle_preset("crazyflie").params;
  const double fmax = 4.0 * P.kf * P.w_max * P.w_max;
  const double d = P.arm / std::sqrt(2.0);
  // high thrust + moderate roll + big yaw: yaw gives way, roll and thrust delivered
  {
    const dyn::Wrench<double> want{0.7 * fmax,
                                   dyn::v3(0.05 * fmax * d, 0.0, 0.3 * fmax * P.km / P.kf)};
    double w[4];
    const dyn::MixInfo info = dyn::mix_inverse(P, want, w);
    EXPECT_EQ(info.rp_scale, 1.0f);
    EXPECT_LT(info.yaw_scale, 1.0f);
    const dyn::Wrench<double> got = dyn::mix_forward(P, w);
    EXPECT_NEAR(got.thrust, want.thrust, 1e-9 * fmax);
    EXPECT_NEAR(got.torque.x, want.torque.x, 1e-9 * fmax * d);
    for (double x : w) EXPECT_LE(x, P.w_max * (1 + 1e-12));
  }
  // huge roll: roll/pitch scaled, thrust still kept, yaw zero
  {
    const dyn::Wrench<double> want{0.5 * fmax,
                                   dyn::v3(2.0 * fmax * d, 0.0, 0.01 * fmax * P.km / P.kf)};
    double w[4];
    const dyn::MixInfo info = dyn::mix_inverse(P, want, w);
    EXPECT_LT(info.rp_scale, 1.0f);
    EXPECT_GT(info.rp_scale, 0.0f);
    EXPECT_EQ(info.yaw_scale, 0.0f);
    EXPECT_NEAR(dyn::mix_forward(P, w).thrust, want.thrust, 1e-9 * fmax);
  }
  // thrust beyond the limit: clamped to the maximum, all rotors at w_max
  {
    double w[4];
    const dyn::MixInfo info =
        dyn::mix_inverse(P, dyn::Wrench<double>{2.0 * fmax, dyn::v3(0.0, 0.0, 0.0)}, w);
    EXPECT_TRUE(info.thrust_clamped);
    for (double x : w) EXPECT_NEAR(x, P.w_max, 1e-9 * P.w_max);
  }
  // fuzz: speeds always within limits
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 1000; ++trial) {
    const dyn::Wrench<double> want{
        (0.5 + u(rng)) * fmax,
        dyn::v3(u(rng) * fmax * d, u(rng) * fmax * d, u(rng) * fmax * P.km / P.kf)};
    double w[4];
    dyn::mix_inverse(P, want, w);
    for (double x : w) {
      EXPECT_GE(x, P.w_min);
      EXPECT_LE(x, P.w_max * (1 + 1e-12));
    }
  }
}

QuadState<double> hover_state(const QuadParams<double>& P) {
  QuadState<double> s{};
  s.p = dyn::v3(1.0, -2.0, 3.0);
  s.q = {1.0, 0.0, 0.0, 0.0};
  for (double& w : s.w) w = hover_rotor_speed(P);
  return s;
}

TEST(Dynamics, HoverIsAnEquilibrium) {
  for (const char* name : {"crazyflie", "hummingbird"}) {
    const QuadParams<double> P = vehicle_preset(name).params;
    QuadState<double> s = hover_state(P);
    const QuadState<double> s0 = s;
    for (int k = 0; k < 2000; ++k)
      s = dyn::integrate_step(P, s, s0.w, 0.001, dyn::Integrator::kRk4);
    EXPECT_NEAR(s.p.z, s0.p.z, 1e-12) << name;
    EXPECT_NEAR(s.p.x, s0.p.x, 1e-12);
    EXPECT_NEAR(s.v.z, 0.0, 1e-12);
    EXPECT_NEAR(s.q.w, 1.0, 1e-15);
    EXPECT_NEAR(s.omega.x, 0.0, 1e-12);
    // float batch with the controller holding the hover point
    const VehiclePreset v = vehicle_preset(name);
    QuadBatch b(Backend::kCpu, batch_params(v.params, 3, false, Randomization{}, 0));
    b.reset_hover(dyn::v3(1.0f, -2.0f, 3.0f));
    const std::vector<float> st0 = b.state();
    dyn::FlatOutput<float> ref{};
    ref.p = dyn::v3(1.0f, -2.0f, 3.0f);
    ref.yaw_c = 1.0f;
    const dyn::Se3Gains<float> g = {
        {float(v.gains.kx[0]), float(v.gains.kx[1]), float(v.gains.kx[2])},
        {float(v.gains.kv[0]), float(v.gains.kv[1]), float(v.gains.kv[2])},
        {float(v.gains.kR[0]), float(v.gains.kR[1]), float(v.gains.kR[2])},
        {float(v.gains.kW[0]), float(v.gains.kW[1]), float(v.gains.kW[2])}};
    for (int k = 0; k < 1000; ++k) b.step_controlled(ref, g, 0.002f, 1, dyn::Integrator::kRk4);
    const std::vector<float> st = b.state();
    for (size_t c = 0; c < st.size(); ++c) {
      const double tol = c >= size_t(13 * 3) ? 1e-3 * std::fabs(st0[c]) : 1e-5;
      EXPECT_NEAR(st[c], st0[c], tol) << name << " component " << c / 3;
    }
  }
}

double state_error(const QuadState<double>& a, const QuadState<double>& b) {
  double e = 0;
  auto add = [&](double x, double y) { e += (x - y) * (x - y); };
  add(a.p.x, b.p.x);
  add(a.p.y, b.p.y);
  add(a.p.z, b.p.z);
  add(a.v.x, b.v.x);
  add(a.v.y, b.v.y);
  add(a.v.z, b.v.z);
  add(a.q.w, b.q.w);
  add(a.q.x, b.q.x);
  add(a.q.y, b.q.y);
  add(a.q.z, b.q.z);
  add(a.omega.x, b.omega.x);
  add(a.omega.y, b.omega.y);
  add(a.omega.z, b.omega.z);
  return std::sqrt(e);
}

QuadState<double> run_const(const QuadParams<double>& P, double dt, double horizon,
                            dyn::Integrator integ) {
  QuadState<double> s = hover_state(P);
  s.v = dyn::v3(1.0, 0.0, 0.5);
  s.omega = dyn::v3(0.5, -0.3, 0.2);
  const double wh = hover_rotor_speed(P);
  const double cmd[4] = {1.02 * wh, 0.99 * wh, 1.01 * wh, 0.98 * wh};
  const int steps = int(std::lround(horizon / dt));
  for (int k = 0; k < steps; ++k) s = dyn::integrate_step(P, s, cmd, dt, integ);
  return s;
}

double fitted_order(const std::vector<double>& dts, const std::vector<double>& errs) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = double(dts.size());
  for (size_t i = 0; i < dts.size(); ++i) {
    const double x = std::log(dts[i]), y = std::log(errs[i]);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

TEST(Dynamics, ObservedOrderRk4AndEuler) {
  const QuadParams<double> P = vehicle_preset("crazyflie").params;  // tau_motor 0.072 s
  const double horizon = 1.0;
  const QuadState<double> ref = run_const(P, 1e-4, horizon, dyn::Integrator::kRk4);
  std::vector<double> dts{0.02, 0.01, 0.005, 0.0025}, e4, e1;
  for (double dt : dts)
    e4.push_back(state_error(run_const(P, dt, horizon, dyn::Integrator::kRk4), ref));
  std::vector<double> dts1{0.004, 0.002, 0.001, 0.0005};
  for (double dt : dts1)
    e1.push_back(state_error(run_const(P, dt, horizon, dyn::Integrator::kEuler), ref));
  const double p4 = fitted_order(dts, e4), p1 = fitted_order(dts1, e1);
  EXPECT_GE(p4, 3.8);
  EXPECT_LE(p4, 4.2);
  EXPECT_GE(p1, 0.9);
  EXPECT_LE(p1, 1.1);
  std::printf("observed order: RK4 %.3f, Euler %.3f\n", p4, p1);
}

// Open loop along the figure eight: rotor speeds from flatness (motor lag and drag off, the
// flatness model's assumptions), sampled at mid-step. The error must shrink with dt.
double flatness_open_loop_error(double dt) {
  QuadParams<double> P = vehicle_preset("crazyflie").params;
  P.tau_motor = 0.0;
  for (double& d : P.drag) d = 0.0;
  AnalyticReference ref;
  ref.kind = "figure8";
  const dyn::FlatOutput<double> f0 = ref.flat(0.0);
  const dyn::FlatState<double> fs0 = dyn::flat_to_state(P, f0);
  QuadState<double> s{};
  s.p = f0.p;
  s.v = f0.v;
  s.q = dyn::R_to_quat(fs0.R);
  s.omega = fs0.omega;
  for (int i = 0; i < 4; ++i) s.w[i] = fs0.w[i];
  const double horizon = 2.0;
  const int steps = int(std::lround(horizon / dt));
  double emax = 0;
  for (int k = 0; k < steps; ++k) {
    const dyn::FlatState<double> fs = dyn::flat_to_state(P, ref.flat((k + 0.5) * dt));
    s = dyn::integrate_step(P, s, fs.w, dt, dyn::Integrator::kRk4);
    const dyn::V3<double> e = s.p - ref.flat((k + 1) * dt).p;
    emax = std::fmax(emax, dyn::norm(e));
  }
  return emax;
}

TEST(Flatness, OpenLoopRoundTripErrorShrinksWithDt) {
  const double e1 = flatness_open_loop_error(0.004);
  const double e2 = flatness_open_loop_error(0.002);
  const double e3 = flatness_open_loop_error(0.001);
  std::printf("flatness open loop max error: %.3g %.3g %.3g m\n", e1, e2, e3);
  EXPECT_LT(e3, 0.01);
  EXPECT_LT(e2, 0.5 * e1);
  EXPECT_LT(e3, 0.5 * e2);
}

TEST(Flatness, RotationMatchesThrustDirectionAndYaw) {
  const QuadParams<double> P = vehicle_preset("hummingbird").params;
  dyn::FlatOutput<double> f{};
  f.a = dyn::v3(1.0, -2.0, 0.5);
  f.yaw_c = std::cos(0.7);
  f.yaw_s = std::sin(0.7);
  const dyn::FlatState<double> s = dyn::flat_to_state(P, f);
  const dyn::V3<double> zb = s.R.col(2);
  const double n = std::sqrt(1.0 + 4.0 + (0.5 + P.gravity) * (0.5 + P.gravity));
  EXPECT_NEAR(zb.x, 1.0 / n, 1e-12);
  EXPECT_NEAR(s.thrust, P.mass * n, 1e-12);
  EXPECT_NEAR(s.R.col(1).x * f.yaw_c + s.R.col(1).y * f.yaw_s, 0.0, 1e-12);  // y_b . x_c = 0
  const dyn::Wrench<double> wr = dyn::mix_forward(P, s.w);
  EXPECT_NEAR(wr.thrust, s.thrust, 1e-9);
}

// A randomised batch flown along the figure eight for `steps` control steps.
std::vector<float> fly_batch(Backend b, const std::vector<dyn::QuadParams<float>>& params,
                             int steps) {
  const VehiclePreset v = vehicle_preset("crazyflie");
  dyn::Se3Gains<float> g;
  for (int k = 0; k < 3; ++k) {
    g.kx[k] = float(v.gains.kx[k]);
    g.kv[k] = float(v.gains.kv[k]);
    g.kR[k] = float(v.gains.kR[k]);
    g.kW[k] = float(v.gains.kW[k]);
  }
  QuadBatch batch(b, params);
  AnalyticReference ref;
  ref.kind = "figure8";
  const dyn::FlatOutput<double> f0 = ref.flat(0.0);
  batch.reset_hover(dyn::v3(float(f0.p.x), float(f0.p.y), float(f0.p.z)));
  const float dt = 0.002f;
  for (int k = 0; k < steps; ++k)
    batch.step_controlled(cast_flat<float>(ref.flat(k * 2 * double(dt))), g, dt, 2,
                          dyn::Integrator::kRk4);
  std::vector<float> out = batch.state();
  const std::vector<float> em = batch.error_max();
  out.insert(out.end(), em.begin(), em.end());
  return out;
}

TEST(QuadBatch, EnvOfBatchEqualsEnvAloneAndRunsRepeat) {
  const VehiclePreset v = vehicle_preset("crazyflie");
  const int64_t n = 9;
  const std::vector<dyn::QuadParams<float>> params =
      batch_params(v.params, n, true, Randomization{}, 42);
  const std::vector<float> all = fly_batch(Backend::kCpu, params, 200);
  EXPECT_EQ(all, fly_batch(Backend::kCpu, params, 200));
  for (int64_t k : {int64_t(0), int64_t(4), int64_t(8)}) {
    const std::vector<float> one = fly_batch(Backend::kCpu, {params[size_t(k)]}, 200);
    for (int c = 0; c < dyn::kStateDim; ++c)
      ASSERT_EQ(one[size_t(c)], all[size_t(c * n + k)]) << k << " " << c;
  }
  // randomised parameters differ between envs, and depend only on (seed, env)
  EXPECT_NE(params[0].mass, params[1].mass);
  const std::vector<dyn::QuadParams<float>> more =
      batch_params(v.params, 20, true, Randomization{}, 42);
  EXPECT_EQ(more[4].mass, params[4].mass);
  EXPECT_EQ(more[8].kf, params[8].kf);
}

TEST(QuadBatch, CudaEqualsCpuBitwise) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
  const VehiclePreset v = vehicle_preset("crazyflie");
  const std::vector<dyn::QuadParams<float>> params =
      batch_params(v.params, 1000, true, Randomization{}, 5);
  EXPECT_EQ(fly_batch(Backend::kCpu, params, 300), fly_batch(Backend::kCuda, params, 300));
}

}  // namespace
}  // namespace aerobatch
