// K control steps in one launch (QuadBatch::rollout_tracking): bitwise the same state and error
// accumulators as K separate step_tracking launches at times t0 + float(k) * (dt * substeps), for
// a domain-randomised batch of envs each on its own minimum-snap trajectory (times before the
// start, across segment boundaries and past the end); CUDA == CPU bit for bit; an env's rollout
// does not depend on the batch; the invalid arguments are refused before anything runs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "envs/vehicles/quad_batch.h"
#include "envs/vehicles/trajectory_batch.h"
#include "envs/vehicles/vehicle.h"
#include "kernels/core/philox.h"
#include "kernels/core/sampling.h"
#include "planners/trajectory/min_snap.h"
#include "tests/support/backends.h"
#include "tests/support/random_trajectory.h"

namespace aerobatch {
namespace {

constexpr int64_t kEnvs = 37;
constexpr float kDt = 0.002f;

MinSnapTrajectory random_trajectory(uint64_t seed, int points) {
  return testing::random_trajectory(seed, points, 0x524F4C4Cu);  // "ROLL"
}

// The envs of one scenario: randomised parameters, a trajectory of 2 to 6 waypoints each, and a
// start offset from the trajectory (so the error accumulators see real errors).
struct Scenario {
  std::vector<dyn::QuadParams<float>> params;
  std::vector<MinSnapTrajectory> trajs;
  std::vector<float> offsets;
  dyn::Se3Gains<float> gains;

  explicit Scenario(int64_t n) {
    const VehiclePreset v = vehicle_preset("crazyflie");
    params = batch_params(v.params, n, true, Randomization{}, 11);
    gains = float_gains(v.gains);
    for (int64_t i = 0; i < n; ++i) {
      trajs.push_back(random_trajectory(uint64_t(i) + 1, 2 + int(i % 5)));
      offsets.push_back(0.01f * float(i % 7) - 0.03f);
    }
  }

  // at rest, off each trajectory's point at time t
  std::vector<dyn::V3<float>> starts(float t) const {
    std::vector<dyn::V3<float>> s;
    for (size_t i = 0; i < trajs.size(); ++i) {
      const dyn::FlatOutput<double> f = trajs[i].flat(std::fmax(double(t), 0.0));
      const float off = offsets[i];
      s.push_back(dyn::v3(float(f.p.x) + off, float(f.p.y) - off, float(f.p.z) + 0.02f));
    }
    return s;
  }

  // the envs `envs` of the scenario, as a batch of their own
  Scenario pick(const std::vector<int64_t>& envs) const {
    Scenario s(0);
    s.gains = gains;
    for (int64_t e : envs) {
      s.params.push_back(params[size_t(e)]);
      s.trajs.push_back(trajs[size_t(e)]);
      s.offsets.push_back(offsets[size_t(e)]);
    }
    return s;
  }
};

// What a flight leaves: the state and the error accumulators.
struct Outcome {
  std::vector<float> state, err_max, err_sq;
  int64_t samples = 0;
};

Outcome outcome_of(const QuadBatch& b) {
  return {b.state(), b.error_max(), b.error_sq_sum(), b.error_samples()};
}

// One launch of the case: control steps, substeps, start time, integrator.
struct Launch {
  int control_steps, substeps;
  float t0;
  dyn::Integrator integ;
};

std::string describe(const Launch& l) {
  return "K " + std::to_string(l.control_steps) + ", substeps " + std::to_string(l.substeps) +
         ", t0 " + std::to_string(l.t0) + (l.integ == dyn::Integrator::kRk4 ? ", rk4" : ", euler");
}

// The launches in order on one batch, by rollout_tracking (one launch each) or by K step_tracking
// calls each, at the times the brief defines, written out here rather than through
// dyn::control_step_time so that the kernel's formula is checked against an independent one.
Outcome fly(Backend b, const Scenario& sc, const std::vector<Launch>& launches, bool rollout,
            int cuda_min_blocks = 2) {
  QuadBatch batch(b, sc.params);
  batch.set_cuda_min_blocks(cuda_min_blocks);
  const TrajectoryBatch refs(b, sc.trajs);
  batch.reset_hover(sc.starts(launches.empty() ? 0.0f : launches[0].t0));
  for (const Launch& l : launches) {
    if (rollout) {
      batch.rollout_tracking(refs, l.t0, sc.gains, kDt, l.substeps, l.control_steps, l.integ);
    } else {
      const float period = kDt * float(l.substeps);
      for (int k = 0; k < l.control_steps; ++k)
        batch.step_tracking(refs, l.t0 + float(k) * period, sc.gains, kDt, l.substeps, l.integ);
    }
  }
  return outcome_of(batch);
}

uint32_t bits(float x) {
  uint32_t u;
  std::memcpy(&u, &x, 4);
  return u;
}

// Every element bit for bit (NaN included), naming the first few that differ.
void expect_bitwise(const std::vector<float>& got, const std::vector<float>& want,
                    const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  int64_t bad = 0;
  for (size_t j = 0; j < want.size(); ++j)
    if (bits(got[j]) != bits(want[j]) && ++bad <= 5)
      ADD_FAILURE() << what << " [" << j << "]: " << got[j] << " != " << want[j];
  EXPECT_EQ(bad, 0) << what << ": elements that differ";
}

void expect_same(const Outcome& got, const Outcome& want, const std::string& what) {
  expect_bitwise(got.state, want.state, what + ": state");
  expect_bitwise(got.err_max, want.err_max, what + ": error_max");
  expect_bitwise(got.err_sq, want.err_sq, what + ": error_sq_sum");
  EXPECT_EQ(got.samples, want.samples) << what << ": samples";
}

// K = 1, 7 and 50, each over two launches in a row (the accumulators carry over), with times
// before the start, across segment boundaries and past the end of the shorter trajectories.
std::vector<std::vector<Launch>> cases() {
  using I = dyn::Integrator;
  return {{{1, 2, 0.5f, I::kRk4}, {1, 2, 0.504f, I::kRk4}},
          {{7, 1, 0.93f, I::kRk4}, {7, 1, 0.944f, I::kRk4}},
          {{7, 3, 1.7f, I::kEuler}, {7, 3, 1.742f, I::kEuler}},
          {{50, 1, -0.05f, I::kRk4}, {50, 1, 0.05f, I::kRk4}},
          {{50, 3, 0.8f, I::kRk4}, {50, 3, 1.1f, I::kRk4}},
          {{50, 2, 2.9f, I::kRk4}, {50, 2, 3.1f, I::kRk4}}};
}

int64_t samples_of(const std::vector<Launch>& ls) {
  int64_t s = 0;
  for (const Launch& l : ls) s += l.control_steps;
  return s;
}

TEST(Rollout, EqualsSeparateControlStepsBitwise) {
  const Scenario sc(kEnvs);
  for (const std::vector<Launch>& ls : cases()) {
    const std::string what = describe(ls[0]);
    const Outcome want = fly(Backend::kCpu, sc, ls, false);
    const Outcome got = fly(Backend::kCpu, sc, ls, true);
    expect_same(got, want, what);
    EXPECT_EQ(got.samples, samples_of(ls)) << what;
    // the comparison means something: finite states that moved, errors seen in every env
    QuadBatch rest(Backend::kCpu, sc.params);
    rest.reset_hover(sc.starts(ls[0].t0));
    const std::vector<float> start = rest.state();
    int64_t moved = 0;
    for (size_t j = 0; j < want.state.size(); ++j) {
      ASSERT_TRUE(std::isfinite(want.state[j])) << what << " [" << j << "]";
      moved += want.state[j] != start[j];
    }
    EXPECT_GT(moved, int64_t(want.state.size() / 2)) << what;
    for (int64_t i = 0; i < kEnvs; ++i) {
      EXPECT_GT(want.err_max[size_t(i)], 0.0f) << what << " env " << i;
      EXPECT_LT(want.err_max[size_t(i)], 0.5f) << what << " env " << i;
    }
  }
}

TEST(Rollout, UntrackedErrorsStayAndSamplesDoNotAdvance) {
  const Scenario sc(kEnvs);
  QuadBatch a(Backend::kCpu, sc.params), b(Backend::kCpu, sc.params);
  const TrajectoryBatch refs(Backend::kCpu, sc.trajs);
  a.reset_hover(sc.starts(0.3f));
  b.reset_hover(sc.starts(0.3f));
  a.rollout_tracking(refs, 0.3f, sc.gains, kDt, 2, 7, dyn::Integrator::kRk4);
  b.rollout_tracking(refs, 0.3f, sc.gains, kDt, 2, 7, dyn::Integrator::kRk4);
  const Outcome before = outcome_of(a);
  EXPECT_EQ(before.samples, 7);
  a.rollout_tracking(refs, 0.328f, sc.gains, kDt, 2, 7, dyn::Integrator::kRk4, false);
  const float period = kDt * float(2);
  for (int k = 0; k < 7; ++k)
    b.step_tracking(refs, 0.328f + float(k) * period, sc.gains, kDt, 2, dyn::Integrator::kRk4,
                    false);
  const Outcome got = outcome_of(a);
  expect_same(got, outcome_of(b), "untracked");
  expect_bitwise(got.err_max, before.err_max, "untracked error_max");
  expect_bitwise(got.err_sq, before.err_sq, "untracked error_sq_sum");
  EXPECT_EQ(got.samples, 7);
}

// rollout_controlled: K references for every env in one launch, the same as K step_controlled
// calls with them; a figure-eight flat output sampled per control step from the closed form here.
dyn::FlatOutput<float> figure_eight(float t) {
  const float w = 1.3f;
  dyn::FlatOutput<float> f{};
  f.p = dyn::v3(0.6f * std::sin(w * t), 0.3f * std::sin(2.0f * w * t), 1.5f);
  f.v = dyn::v3(0.6f * w * std::cos(w * t), 0.6f * w * std::cos(2.0f * w * t), 0.0f);
  f.a = dyn::v3(-0.6f * w * w * std::sin(w * t), -1.2f * w * w * std::sin(2.0f * w * t), 0.0f);
  f.yaw_c = 1.0f;  // heading +x
  return f;
}

Outcome fly_controlled(Backend b, const Scenario& sc, int launches, int k, int substeps,
                       bool rollout, int cuda_min_blocks = 2) {
  QuadBatch batch(b, sc.params);
  batch.set_cuda_min_blocks(cuda_min_blocks);
  batch.reset_hover(dyn::v3(0.05f, -0.02f, 1.45f));
  const float period = kDt * float(substeps);
  for (int l = 0; l < launches; ++l) {
    std::vector<dyn::FlatOutput<float>> refs;
    for (int j = 0; j < k; ++j) refs.push_back(figure_eight(float(l * k + j) * period));
    if (rollout) {
      batch.rollout_controlled(refs, sc.gains, kDt, substeps, dyn::Integrator::kRk4);
    } else {
      for (const dyn::FlatOutput<float>& r : refs)
        batch.step_controlled(r, sc.gains, kDt, substeps, dyn::Integrator::kRk4);
    }
  }
  return outcome_of(batch);
}

TEST(Rollout, ControlledEqualsSeparateControlStepsBitwise) {
  const Scenario sc(kEnvs);
  for (const auto& [k, substeps] : {std::pair<int, int>{1, 1}, {10, 1}, {7, 3}, {64, 2}}) {
    const std::string what = "K " + std::to_string(k) + ", substeps " + std::to_string(substeps);
    const Outcome want = fly_controlled(Backend::kCpu, sc, 3, k, substeps, false);
    const Outcome got = fly_controlled(Backend::kCpu, sc, 3, k, substeps, true);
    expect_same(got, want, what);
    EXPECT_EQ(got.samples, 3 * k) << what;
    for (int64_t i = 0; i < kEnvs; ++i) EXPECT_GT(want.err_max[size_t(i)], 0.0f) << what;
    if (cuda_available())
      for (int blocks : {1, 2, 3})
        expect_same(fly_controlled(Backend::kCuda, sc, 3, k, substeps, true, blocks), want,
                    "cuda/b" + std::to_string(blocks) + ", " + what);
  }
  QuadBatch batch(Backend::kCpu, sc.params);
  EXPECT_THROW(batch.rollout_controlled({}, sc.gains, kDt, 1, dyn::Integrator::kRk4),
               std::invalid_argument);
  EXPECT_THROW(batch.rollout_controlled(std::vector<dyn::FlatOutput<float>>(1025), sc.gains, kDt, 1,
                                        dyn::Integrator::kRk4),
               std::invalid_argument);
}

TEST(Rollout, CudaEqualsCpuBitwise) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
  const Scenario sc(kEnvs);
  for (const std::vector<Launch>& ls : cases()) {
    const Outcome cpu = fly(Backend::kCpu, sc, ls, true);
    for (int blocks : {1, 2, 3})
      expect_same(fly(Backend::kCuda, sc, ls, true, blocks), cpu,
                  "cuda/b" + std::to_string(blocks) + ", " + describe(ls[0]));
    // and the K separate launches on CUDA
    expect_same(fly(Backend::kCuda, sc, ls, false), cpu, "cuda steps, " + describe(ls[0]));
  }
}

TEST(Rollout, EnvAloneEqualsEnvInTheBatch) {
  const Scenario sc(kEnvs);
  const std::vector<Launch> ls = cases()[4];  // K = 50, 3 substeps
  for (Backend b : testing::backends_under_test()) {
    const Outcome all = fly(b, sc, ls, true);
    for (int64_t e : {int64_t(0), int64_t(17), int64_t(36)}) {
      const Outcome one = fly(b, sc.pick({e}), ls, true);
      std::vector<float> mine(dyn::kStateDim);
      for (int c = 0; c < dyn::kStateDim; ++c) mine[size_t(c)] = all.state[size_t(c * kEnvs + e)];
      const std::string what = std::string(backend_name(b)) + " env " + std::to_string(e);
      expect_bitwise(one.state, mine, what + ": state");
      expect_bitwise(one.err_max, {all.err_max[size_t(e)]}, what + ": error_max");
      expect_bitwise(one.err_sq, {all.err_sq[size_t(e)]}, what + ": error_sq_sum");
    }
  }
}

// The exception's message contains every one of `parts`.
template <class F>
void expect_invalid(const F& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no exception; wanted one naming " << parts[0];
  } catch (const std::invalid_argument& e) {
    for (const std::string& p : parts)
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what() << " lacks " << p;
  }
}

TEST(Rollout, RefusesInvalidArgumentsBeforeRunning) {
  const Scenario sc(5);
  QuadBatch batch(Backend::kCpu, sc.params);
  const TrajectoryBatch refs(Backend::kCpu, sc.trajs);
  batch.reset_hover(sc.starts(0.0f));
  const Outcome before = outcome_of(batch);
  const dyn::Integrator rk4 = dyn::Integrator::kRk4;
  for (int k : {0, -1, 1025, 1 << 30})
    expect_invalid([&] { batch.rollout_tracking(refs, 0.0f, sc.gains, kDt, 1, k, rk4); },
                   {"control_steps", std::to_string(k), "1..1024"});
  const TrajectoryBatch fewer(Backend::kCpu, sc.pick({0, 1, 2, 3}).trajs);
  expect_invalid([&] { batch.rollout_tracking(fewer, 0.0f, sc.gains, kDt, 1, 7, rk4); },
                 {"rollout_tracking", "one trajectory per env"});
  expect_invalid([&] { batch.step_tracking(fewer, 0.0f, sc.gains, kDt, 1, rk4); },
                 {"step_tracking", "one trajectory per env"});
  if (cuda_available()) {
    const TrajectoryBatch on_gpu(Backend::kCuda, sc.trajs);
    expect_invalid([&] { batch.rollout_tracking(on_gpu, 0.0f, sc.gains, kDt, 1, 7, rk4); },
                   {"rollout_tracking", "backend"});
  }
  // nothing ran
  expect_same(outcome_of(batch), before, "after the refusals");

  // the bounds themselves are accepted
  batch.rollout_tracking(refs, 0.0f, sc.gains, kDt, 1, 1, rk4);
  batch.rollout_tracking(refs, 0.0f, sc.gains, kDt, 1, 1024, rk4);
  EXPECT_EQ(batch.error_samples(), 1025);
}

TEST(Rollout, ControlStepTimeIsTheWrittenFormula) {
  for (float t0 : {0.0f, 0.37f, -0.05f, 2.9f, 1234.5f})
    for (int substeps : {1, 2, 3})
      for (int k : {1, 2, 7, 49, 1023}) {
        const float period = kDt * float(substeps);
        EXPECT_EQ(bits(dyn::control_step_time(t0, k, period)), bits(t0 + float(k) * period))
            << t0 << " " << substeps << " " << k;
      }
  // step 0 is the launch's own time, bit for bit
  for (float t0 : {-0.0f, 0.0f, 0.37f})
    for (float period : {0.004f, INFINITY, NAN})
      EXPECT_EQ(bits(dyn::control_step_time(t0, 0, period)), bits(t0)) << t0 << " " << period;
}

}  // namespace
}  // namespace aerobatch
