#include "envs/vehicles/quad_batch.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "host/parallel_for.h"

namespace aerobatch {

QuadBatch::QuadBatch(Backend backend, const std::vector<dyn::QuadParams<float>>& params)
    : backend_(backend),
      n_(int64_t(params.size())),
      state_(backend, dyn::kStateDim * int64_t(params.size())),
      params_(buffer_from_host(backend, params)),
      err_max_(backend, int64_t(params.size())),
      err_sq_(backend, int64_t(params.size())) {
  err_max_.fill_bytes(0);
  err_sq_.fill_bytes(0);
  reset_hover(dyn::v3(0.0f, 0.0f, 0.0f));
}

void QuadBatch::reset_hover(dyn::V3<float> p) {
  reset_hover(std::vector<dyn::V3<float>>(size_t(n_), p));
}

void QuadBatch::reset_hover(const std::vector<dyn::V3<float>>& positions) {
  if (int64_t(positions.size()) != n_)
    throw std::invalid_argument("QuadBatch::reset_hover: one position per env");
  std::vector<float> s(size_t(dyn::kStateDim * n_), 0.0f);
  std::vector<dyn::QuadParams<float>> par = params_.to_host();
  for (int64_t i = 0; i < n_; ++i) {
    dyn::QuadState<float> q{};
    q.p = positions[size_t(i)];
    q.q = {1.0f, 0.0f, 0.0f, 0.0f};
    const dyn::QuadParams<float>& P = par[size_t(i)];
    const float wh = std::sqrt(P.mass * P.gravity / (4.0f * P.kf));
    for (int k = 0; k < 4; ++k) q.w[k] = wh;
    dyn::store_state(s.data(), n_, i, q);
  }
  set_state(s);
  err_max_.fill_bytes(0);
  err_sq_.fill_bytes(0);
  samples_ = 0;
}

void QuadBatch::set_state(const std::vector<float>& soa) {
  if (int64_t(soa.size()) != dyn::kStateDim * n_)
    throw std::invalid_argument("QuadBatch::set_state: size must be kStateDim * n");
  if (n_ > 0) state_.copy_from_host(soa.data(), int64_t(soa.size()));
}

std::vector<float> QuadBatch::state() const { return state_.to_host(); }

dyn::QuadState<float> QuadBatch::env_state(int64_t env) const {
  if (env < 0 || env >= n_) throw std::out_of_range("QuadBatch::env_state: env out of range");
  // copies only this env's kStateDim values, not the whole batch
  float s[dyn::kStateDim];
  for (int c = 0; c < dyn::kStateDim; ++c)
    detail::backend_copy(Backend::kCpu, &s[c], backend_, state_.data() + c * n_ + env,
                         sizeof(float));
  return dyn::load_state(s, 1, 0);
}

dyn::QuadBatchStep QuadBatch::step_body(float dt, int substeps, dyn::Integrator integ,
                                        bool track_error) {
  dyn::QuadBatchStep body{};
  body.state = state_.data();
  body.params = params_.data();
  body.err_max = track_error ? err_max_.data() : nullptr;
  body.err_sq = track_error ? err_sq_.data() : nullptr;
  body.n = n_;
  body.dt = dt;
  body.substeps = substeps;
  body.integ = integ;
  return body;
}

void QuadBatch::step_controlled(const dyn::FlatOutput<float>& ref,
                                const dyn::Se3Gains<float>& gains, float dt, int substeps,
                                dyn::Integrator integ, bool track_error) {
  dyn::QuadBatchStep body = step_body(dt, substeps, integ, track_error);
  body.ref = ref;
  body.gains = gains;
  launch(body);
  if (track_error) ++samples_;
}

void QuadBatch::rollout_controlled(const std::vector<dyn::FlatOutput<float>>& refs,
                                   const dyn::Se3Gains<float>& gains, float dt, int substeps,
                                   dyn::Integrator integ, bool track_error) {
  const int64_t k = int64_t(refs.size());
  if (k < 1 || k > kMaxControlSteps)
    throw std::invalid_argument("QuadBatch::rollout_controlled: refs: got " + std::to_string(k) +
                                " references; allowed: 1.." + std::to_string(kMaxControlSteps) +
                                " (one per control step)");
  if (ref_seq_.size() != k) ref_seq_ = Buffer<dyn::FlatOutput<float>>(backend_, k);
  ref_seq_.copy_from_host(refs.data(), k);
  dyn::QuadBatchStep body = step_body(dt, substeps, integ, track_error);
  body.gains = gains;
  body.ref_seq = ref_seq_.data();
  body.control_steps = int(k);
  launch(body);
  if (track_error) samples_ += k;
}

void QuadBatch::step_tracking(const TrajectoryBatch& refs, float t,
                              const dyn::Se3Gains<float>& gains, float dt, int substeps,
                              dyn::Integrator integ, bool track_error) {
  track("QuadBatch::step_tracking", refs, t, gains, dt, substeps, 1, integ, track_error);
}

void QuadBatch::rollout_tracking(const TrajectoryBatch& refs, float t0,
                                 const dyn::Se3Gains<float>& gains, float dt, int substeps,
                                 int control_steps, dyn::Integrator integ, bool track_error) {
  if (control_steps < 1 || control_steps > kMaxControlSteps)
    throw std::invalid_argument("QuadBatch::rollout_tracking: control_steps: got " +
                                std::to_string(control_steps) + "; allowed: 1.." +
                                std::to_string(kMaxControlSteps));
  track("QuadBatch::rollout_tracking", refs, t0, gains, dt, substeps, control_steps, integ,
        track_error);
}

void QuadBatch::track(const char* api, const TrajectoryBatch& refs, float t0,
                      const dyn::Se3Gains<float>& gains, float dt, int substeps, int control_steps,
                      dyn::Integrator integ, bool track_error) {
  if (refs.size() != n_ || refs.backend() != backend_)
    throw std::invalid_argument(std::string(api) +
                                ": one trajectory per env, on the batch's backend");
  dyn::QuadBatchStep body = step_body(dt, substeps, integ, track_error);
  body.gains = gains;
  body.traj = refs.view();
  body.t_ref = t0;
  body.control_steps = control_steps;
  body.control_period = dt * float(substeps);  // rounded once, as the callers' times are
  launch(body);
  if (track_error) samples_ += control_steps;
}

void QuadBatch::step_open_loop(const float* w_cmd, float dt, int substeps, dyn::Integrator integ) {
  dyn::QuadBatchStep body = step_body(dt, substeps, integ, false);
  body.w_cmd_open = w_cmd;
  launch(body);
}

void QuadBatch::set_cuda_min_blocks(int blocks) {
  if (blocks < 1 || blocks > 3)
    throw std::invalid_argument("QuadBatch::set_cuda_min_blocks: 1, 2 or 3");
  cuda_min_blocks_ = blocks;
}

void QuadBatch::launch(const dyn::QuadBatchStep& body) const {
  switch (cuda_min_blocks_) {
    case 2: parallel_for_bounded<2>(backend_, n_, body); break;
    case 3: parallel_for_bounded<3>(backend_, n_, body); break;
    default: parallel_for(backend_, n_, body); break;
  }
}

int64_t QuadBatch::bytes_per_env_launch(bool track_error) {
  return int64_t(2 * dyn::kStateDim * sizeof(float) + sizeof(dyn::QuadParams<float>) +
                 (track_error ? 4 * sizeof(float) : 0));
}

}  // namespace aerobatch
