// SE(3) tracking control with flatness feed-forward: recovery from a near upside-down attitude,
// and figure-eight tracking within 0.15 m for both presets (float batches, CPU backend).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "envs/vehicles/quad_batch.h"
#include "envs/vehicles/vehicle.h"
#include "planners/trajectory/reference.h"

namespace aerobatch {
namespace {

class Control : public ::testing::TestWithParam<const char*> {};

TEST_P(Control, RecoversFrom170DegreeRoll) {
  const VehiclePreset v = vehicle_preset(GetParam());
  QuadBatch b(Backend::kCpu, batch_params(v.params, 1, false, Randomization{}, 0));
  b.reset_hover(dyn::v3(0.0f, 0.0f, 2.0f));
  std::vector<float> s = b.state();
  const double half = 0.5 * 170.0 * M_PI / 180.0;
  s[6] = float(std::cos(half));
  s[7] = float(std::sin(half));
  b.set_state(s);
  dyn::FlatOutput<float> ref{};
  ref.p = dyn::v3(0.0f, 0.0f, 2.0f);
  ref.yaw_c = 1.0f;
  const float dt = 0.002f;
  // upright within 2 s; back at the hover point (it falls meanwhile: the crazyflie several
  // metres, thrust limited to 0.8 of its maximum) within 8 s
  for (int k = 0; k < 1000; ++k)
    b.step_controlled(ref, float_gains(v.gains), dt, 1, dyn::Integrator::kRk4);
  EXPECT_GT(std::fabs(b.env_state(0).q.w), 0.99f) << GetParam();
  for (int k = 0; k < 3000; ++k)
    b.step_controlled(ref, float_gains(v.gains), dt, 1, dyn::Integrator::kRk4);
  const dyn::QuadState<float> e = b.env_state(0);
  EXPECT_LT(dyn::norm(e.p - ref.p), 0.05f) << GetParam();
  EXPECT_GT(std::fabs(e.q.w), 0.999f);
  EXPECT_LT(dyn::norm(e.omega), 0.05f);
  EXPECT_LT(dyn::norm(e.v), 0.05f);
}

TEST_P(Control, TracksFigureEight) {
  const VehiclePreset v = vehicle_preset(GetParam());
  const int64_t n = 4;  // randomised envs
  QuadBatch b(Backend::kCpu, batch_params(v.params, n, true, Randomization{}, 17));
  AnalyticReference ref;
  ref.kind = "figure8";
  const dyn::FlatOutput<double> f0 = ref.flat(0.0);
  b.reset_hover(dyn::v3(float(f0.p.x), float(f0.p.y), float(f0.p.z)));
  const float dt = 0.002f;
  const int transient = 1500, total = 6000;  // 3 s of transient (starts at rest), 12 s in all
  for (int k = 0; k < total; ++k)
    b.step_controlled(cast_flat<float>(ref.flat(k * double(dt))), float_gains(v.gains), dt, 1,
                      dyn::Integrator::kRk4, k >= transient);
  const std::vector<float> em = b.error_max();
  for (int64_t i = 0; i < n; ++i) EXPECT_LT(em[size_t(i)], 0.15f) << GetParam() << " env " << i;
  std::printf("%s figure8 max error env0 %.4f m\n", GetParam(), em[0]);
}

INSTANTIATE_TEST_SUITE_P(Presets, Control, ::testing::Values("crazyflie", "hummingbird"));

}  // namespace
}  // namespace aerobatch
