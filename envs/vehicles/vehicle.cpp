#include "envs/vehicles/vehicle.h"

#include <cmath>

#include "host/error.h"
#include "kernels/core/philox.h"
#include "kernels/core/sampling.h"

namespace aerobatch {

namespace {

dyn::Se3Gains<double> make_gains(double wx, double zx, double wz, double wr, double zr,
                                 double wyaw) {
  dyn::Se3Gains<double> g;
  for (int k = 0; k < 3; ++k) {
    const double w = k < 2 ? wx : wz;
    g.kx[k] = w * w;
    g.kv[k] = 2.0 * zx * w;
    const double a = k < 2 ? wr : wyaw;
    g.kR[k] = a * a;
    g.kW[k] = 2.0 * zr * a;
  }
  return g;
}

}  // namespace

std::vector<std::string> vehicle_preset_names() { return {"crazyflie", "hummingbird"}; }

VehiclePreset vehicle_preset(const std::string& name, const std::string& field) {
  VehiclePreset v;
  v.name = name;
  dyn::QuadParams<double>& p = v.params;
  p.gravity = 9.81;
  p.w_min = 0.0;
  if (name == "crazyflie") {
    p.mass = 0.030;
    p.inertia[0] = 1.43e-5;
    p.inertia[1] = 1.43e-5;
    p.inertia[2] = 2.89e-5;
    p.arm = 0.043;
    p.kf = 2.3e-8;
    p.km = 7.8e-10;
    p.w_max = 2500.0;
    p.tau_motor = 0.072;
    p.drag[0] = 0.01;
    p.drag[1] = 0.01;
    p.drag[2] = 0.02;
    // motor lag 72 ms bounds the attitude loop: ~9 rad/s attitude, ~3 rad/s position
    v.gains = make_gains(3.0, 0.9, 3.0, 9.0, 0.8, 5.0);
  } else if (name == "hummingbird") {
    p.mass = 0.5;
    p.inertia[0] = 3.65e-3;
    p.inertia[1] = 3.68e-3;
    p.inertia[2] = 7.03e-3;
    p.arm = 0.17;
    p.kf = 5.57e-6;
    p.km = 1.36e-7;
    p.w_max = 1500.0;
    p.tau_motor = 0.005;
    p.drag[0] = 0.05;
    p.drag[1] = 0.05;
    p.drag[2] = 0.1;
    v.gains = make_gains(4.0, 0.9, 4.0, 25.0, 0.8, 10.0);
  } else {
    throw InputError(field, name, "crazyflie, hummingbird");
  }
  return v;
}

dyn::Se3Gains<float> float_gains(const dyn::Se3Gains<double>& g) {
  dyn::Se3Gains<float> f;
  for (int k = 0; k < 3; ++k) {
    f.kx[k] = float(g.kx[k]);
    f.kv[k] = float(g.kv[k]);
    f.kR[k] = float(g.kR[k]);
    f.kW[k] = float(g.kW[k]);
  }
  return f;
}

double hover_rotor_speed(const dyn::QuadParams<double>& p) {
  return std::sqrt(p.mass * p.gravity / (4.0 * p.kf));
}

dyn::QuadParams<double> randomized_params(const dyn::QuadParams<double>& base,
                                          const Randomization& r, uint64_t seed, int64_t env) {
  const RandomStream rs{seed, kVehicleRandomPurpose};
  const Philox4x32Counter a = rs.draw4(uint64_t(env), 0);
  const Philox4x32Counter b = rs.draw4(uint64_t(env), 1);
  const uint32_t bits[8] = {a.v[0], a.v[1], a.v[2], a.v[3], b.v[0], b.v[1], b.v[2], b.v[3]};
  auto f = [&](int k, double rel) {
    return 1.0 + rel * (2.0 * double(uniform_float(bits[k])) - 1.0);
  };
  dyn::QuadParams<double> p = base;
  p.mass *= f(0, r.mass);
  const double fi = f(1, r.inertia);
  for (double& i : p.inertia) i *= fi;
  p.arm *= f(2, r.arm);
  p.kf *= f(3, r.kf);
  p.km *= f(4, r.km);
  p.tau_motor *= f(5, r.tau_motor);
  const double fd = f(6, r.drag);
  for (double& d : p.drag) d *= fd;
  return p;
}

std::vector<dyn::QuadParams<float>> batch_params(const dyn::QuadParams<double>& base, int64_t n,
                                                 bool randomize, const Randomization& r,
                                                 uint64_t seed) {
  std::vector<dyn::QuadParams<float>> out(size_t(n < 0 ? 0 : n));
  for (int64_t i = 0; i < n; ++i)
    out[size_t(i)] =
        dyn::cast_params<float>(randomize ? randomized_params(base, r, seed, i) : base);
  return out;
}

}  // namespace aerobatch
