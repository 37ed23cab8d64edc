// Per-env trajectories in the batched step: det_sincos against the library; the float SoA
// evaluator against the double-precision host trajectory at many times (inside, at segment
// boundaries, before the start and after the end); a randomised batch of vehicles, each flying
// its own minimum-snap trajectory, tracks it within 0.15 m and ends at its last waypoint; an env's
// flight does not depend on the batch; every backend gives the same bits.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "envs/vehicles/quad_batch.h"
#include "envs/vehicles/trajectory_batch.h"
#include "envs/vehicles/vehicle.h"
#include "kernels/core/det_math.h"
#include "kernels/core/philox.h"
#include "kernels/core/sampling.h"
#include "planners/trajectory/min_snap.h"
#include "tests/support/backends.h"
#include "tests/support/random_trajectory.h"

namespace aerobatch {
namespace {

TEST(DetSinCos, MatchesTheLibraryToDoubleRounding) {
  double worst = 0.0;
  for (int i = -200000; i <= 200000; ++i) {
    const double x = i * 2.5e-4;  // [-50, 50]
    double s = 0, c = 0;
    det_sincos(x, &s, &c);
    worst = std::fmax(worst, std::fmax(std::fabs(s - std::sin(x)), std::fabs(c - std::cos(x))));
  }
  EXPECT_LT(worst, 1e-15);
  for (double x : {1e3, -7777.7, 123456.789, 999999.0}) {
    double s = 0, c = 0;
    det_sincos(x, &s, &c);
    EXPECT_NEAR(s, std::sin(x), 1e-12) << x;
    EXPECT_NEAR(c, std::cos(x), 1e-12) << x;
  }
  double s = 1, c = 0;
  det_sincos(0.0, &s, &c);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(c, 1.0);
  det_sincos(NAN, &s, &c);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(c, 1.0);
}

MinSnapTrajectory random_trajectory(uint64_t seed, int points) {
  return testing::random_trajectory(seed, points, 0x54524A00u);  // "TRJ"
}

// n trajectories of 2 to max_points waypoints
std::vector<MinSnapTrajectory> random_trajectories(int64_t n, int max_points = 6) {
  std::vector<MinSnapTrajectory> t;
  for (int64_t i = 0; i < n; ++i)
    t.push_back(random_trajectory(uint64_t(i) + 1, 2 + int(i % (max_points - 1))));
  return t;
}

TEST(TrajectoryBatch, FloatEvaluatorMatchesTheHostTrajectory) {
  const std::vector<MinSnapTrajectory> trajs = random_trajectories(7);
  const TrajectoryBatch batch(Backend::kCpu, trajs);
  EXPECT_EQ(batch.max_segments(), 5);
  const dyn::TrajectoryBatchView v = batch.view();
  for (int64_t i = 0; i < batch.size(); ++i) {
    const MinSnapTrajectory& t = trajs[size_t(i)];
    std::vector<double> times;
    for (int k = -20; k <= 420; ++k) times.push_back(t.total_time() * k / 400.0);
    for (double s : t.start_times) times.push_back(s);
    for (double time : times) {
      const dyn::FlatOutput<double> want = t.flat(time);
      const dyn::FlatOutput<float> got = v.flat(i, float(time));
      // float coefficients and time: relative 1e-5 of each quantity's scale on these paths
      auto near = [&](double a, double b, double tol, const char* what) {
        EXPECT_NEAR(a, b, tol) << what << " env " << i << " t " << time;
      };
      near(got.p.x, want.p.x, 2e-5, "p.x");
      near(got.p.y, want.p.y, 2e-5, "p.y");
      near(got.p.z, want.p.z, 2e-5, "p.z");
      near(got.v.x, want.v.x, 2e-4, "v.x");
      near(got.a.y, want.a.y, 2e-3, "a.y");
      near(got.j.z, want.j.z, 2e-2, "j.z");
      near(got.s.x, want.s.x, 2e-1, "s.x");
      near(got.yaw_c, want.yaw_c, 2e-5, "yaw_c");
      near(got.yaw_s, want.yaw_s, 2e-5, "yaw_s");
      near(got.yaw_rate, want.yaw_rate, 2e-4, "yaw_rate");
    }
  }
  EXPECT_THROW(TrajectoryBatch(Backend::kCpu, {MinSnapTrajectory{}}), std::invalid_argument);
}

struct Flight {
  std::vector<float> state, err_max;
};

// Envs `envs` of a batch, each along its own trajectory, for the longest of all of `trajs` plus
// 2 s (the same number of steps whichever envs fly).
Flight fly_own_trajectories(Backend b, const std::vector<MinSnapTrajectory>& trajs,
                            uint64_t params_seed, const std::vector<int64_t>& envs) {
  const VehiclePreset v = vehicle_preset("crazyflie");
  const std::vector<dyn::QuadParams<float>> all_params =
      batch_params(v.params, 64, true, Randomization{}, params_seed);
  std::vector<dyn::QuadParams<float>> params;
  std::vector<MinSnapTrajectory> mine;
  std::vector<dyn::V3<float>> starts;
  double longest = 0.0;
  for (const MinSnapTrajectory& t : trajs) longest = std::fmax(longest, t.total_time());
  for (int64_t e : envs) {
    params.push_back(all_params[size_t(e)]);
    mine.push_back(trajs[size_t(e)]);
    const dyn::FlatOutput<double> f0 = trajs[size_t(e)].flat(0.0);
    starts.push_back(dyn::v3(float(f0.p.x), float(f0.p.y), float(f0.p.z)));
  }
  QuadBatch batch(b, params);
  const TrajectoryBatch refs(b, mine);
  batch.reset_hover(starts);
  const float dt = 0.002f;
  const dyn::Se3Gains<float> g = float_gains(v.gains);
  const int64_t steps = int64_t(std::ceil((longest + 2.0) / (2.0 * dt)));
  for (int64_t k = 0; k < steps; ++k)
    batch.step_tracking(refs, float(double(k) * 2.0 * dt), g, dt, 2, dyn::Integrator::kRk4);
  return {batch.state(), batch.error_max()};
}

TEST(QuadBatchTrajectories, EachEnvTracksItsOwnAndEndsAtItsLastWaypoint) {
  const int64_t n = 12;
  const std::vector<MinSnapTrajectory> trajs = random_trajectories(n);
  std::vector<int64_t> envs;
  for (int64_t i = 0; i < n; ++i) envs.push_back(i);
  const Flight f = fly_own_trajectories(Backend::kCpu, trajs, 3, envs);
  for (int64_t i = 0; i < n; ++i) {
    EXPECT_LT(f.err_max[size_t(i)], 0.15f) << "env " << i;
    const dyn::QuadState<float> s = dyn::load_state(f.state.data(), n, i);
    const dyn::FlatOutput<double> end = trajs[size_t(i)].flat(trajs[size_t(i)].total_time());
    const double dx = s.p.x - end.p.x, dy = s.p.y - end.p.y, dz = s.p.z - end.p.z;
    EXPECT_LT(std::sqrt(dx * dx + dy * dy + dz * dz), 0.05) << "env " << i;
  }
  // different trajectories really are flown: the end points differ
  EXPECT_NE(f.state[0], f.state[1]);
}

TEST(QuadBatchTrajectories, EnvOfBatchEqualsEnvAloneOnEveryBackend) {
  const std::vector<MinSnapTrajectory> trajs = random_trajectories(9, 3);
  const std::vector<int64_t> all{0, 1, 2, 3, 4, 5, 6, 7, 8};
  const Flight cpu = fly_own_trajectories(Backend::kCpu, trajs, 8, all);
  for (int64_t k : {int64_t(2), int64_t(7)}) {
    const Flight one = fly_own_trajectories(Backend::kCpu, trajs, 8, {k});
    for (int c = 0; c < dyn::kStateDim; ++c)
      ASSERT_EQ(one.state[size_t(c)], cpu.state[size_t(c * 9 + k)]) << k << " " << c;
    ASSERT_EQ(one.err_max[0], cpu.err_max[size_t(k)]);
  }
  for (Backend b : testing::backends_under_test()) {
    const Flight f = fly_own_trajectories(b, trajs, 8, all);
    ASSERT_EQ(std::memcmp(f.state.data(), cpu.state.data(), cpu.state.size() * 4), 0)
        << backend_name(b);
    ASSERT_EQ(f.err_max, cpu.err_max) << backend_name(b);
  }
}

}  // namespace
}  // namespace aerobatch
