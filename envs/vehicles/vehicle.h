// Vehicle parameters: presets, controller gains per preset, and seeded per-env domain
// randomisation. Rotor layout and spin directions: kernels/dynamics/params.h (X configuration).
//
// Parameter sources (see vehicle.cpp for the numbers):
//  - mass, inertia, arm, kf, max rotor speed, motor time constant: FACTS.md (RotorPy's
//    crazyflie_params.py / hummingbird_params.py).
//  - km (yaw torque coefficient): RotorPy's k_m as I recall it (crazyflie 7.8e-10,
//    hummingbird 1.36e-7 N m/(rad/s)^2); not in FACTS.md, so treat it as "RotorPy, unverified".
//  - min rotor speed 0 (RotorPy's rotor_speed_min).
//  - linear body drag: assumed (RotorPy models quadratic parasitic drag instead); crazyflie
//    0.01 N/(m/s) horizontal, 0.02 vertical; hummingbird 0.05 / 0.1 (assumed, small).
//  - gains: chosen here (natural frequencies), tuned to the figure-eight test.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "kernels/dynamics/params.h"
#include "kernels/dynamics/se3_control.h"

namespace aerobatch {

struct VehiclePreset {
  std::string name;
  dyn::QuadParams<double> params;
  dyn::Se3Gains<double> gains;
};

// "crazyflie" or "hummingbird"; throws InputError(field, name, allowed) otherwise.
VehiclePreset vehicle_preset(const std::string& name, const std::string& field = "--vehicle");
std::vector<std::string> vehicle_preset_names();

// Relative half-ranges of the per-env randomisation: each parameter is multiplied by
// (1 + r u), u uniform in [-1, 1), drawn from Philox keyed by (seed, env, purpose).
struct Randomization {
  double mass = 0.1, inertia = 0.1, arm = 0.05, kf = 0.05, km = 0.05, tau_motor = 0.1, drag = 0.2;
};

constexpr uint32_t kVehicleRandomPurpose = 0x56454831u;  // "VEH1"

// Parameters of env `env` for this seed (env's value depends on nothing but (seed, env)).
dyn::QuadParams<double> randomized_params(const dyn::QuadParams<double>& base,
                                          const Randomization& r, uint64_t seed, int64_t env);

// Parameters of envs [0, n): all equal to base when randomize is false.
std::vector<dyn::QuadParams<float>> batch_params(const dyn::QuadParams<double>& base, int64_t n,
                                                 bool randomize, const Randomization& r,
                                                 uint64_t seed);

dyn::Se3Gains<float> float_gains(const dyn::Se3Gains<double>& g);

// The hover rotor speed sqrt(m g / (4 kf)).
double hover_rotor_speed(const dyn::QuadParams<double>& p);

}  // namespace aerobatch
