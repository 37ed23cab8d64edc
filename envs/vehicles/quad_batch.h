// The batched stepping host API: owns the SoA state of n quadrotors (env index fastest, see
// kernels/dynamics/batch_step.h), their parameters and the per-env tracking-error accumulators,
// on one backend, and launches the batched step.
#pragma once

#include <cstdint>
#include <vector>

#include "envs/vehicles/trajectory_batch.h"
#include "host/backend.h"
#include "host/buffer.h"
#include "kernels/dynamics/batch_step.h"

namespace aerobatch {

class QuadBatch {
 public:
  QuadBatch(Backend backend, const std::vector<dyn::QuadParams<float>>& params);

  int64_t size() const { return n_; }
  Backend backend() const { return backend_; }

  // Every env at rest at p with identity attitude and rotors at their hover speed.
  void reset_hover(dyn::V3<float> p);
  // The same with env i at positions[i] (one per env; std::invalid_argument otherwise).
  void reset_hover(const std::vector<dyn::V3<float>>& positions);
  // Full state from the host (kStateDim x n SoA).
  void set_state(const std::vector<float>& soa);
  std::vector<float> state() const;  // kStateDim x n SoA
  dyn::QuadState<float> env_state(int64_t env) const;

  // Control once against ref (same reference for all envs), then `substeps` steps of dt.
  void step_controlled(const dyn::FlatOutput<float>& ref, const dyn::Se3Gains<float>& gains,
                       float dt, int substeps, dyn::Integrator integ, bool track_error = true);
  // Control once against each env's own trajectory at time t (`refs` has one per env, on this
  // backend), then `substeps` steps of dt. Throws std::invalid_argument on a size or backend
  // mismatch.
  void step_tracking(const TrajectoryBatch& refs, float t, const dyn::Se3Gains<float>& gains,
                     float dt, int substeps, dyn::Integrator integ, bool track_error = true);
  // K = refs.size() (1..1024) control steps of step_controlled in one launch, control step k
  // against refs[k] for every env, the state held in registers between them: bitwise the same as
  // K step_controlled calls with those references. Throws std::invalid_argument for K outside
  // 1..1024.
  void rollout_controlled(const std::vector<dyn::FlatOutput<float>>& refs,
                          const dyn::Se3Gains<float>& gains, float dt, int substeps,
                          dyn::Integrator integ, bool track_error = true);
  // `control_steps` (K, 1..1024) control steps of step_tracking in one launch, the state held in
  // registers between them: control step k tracks each env's trajectory at
  // dyn::control_step_time(t0, k, dt * substeps) (dt * substeps rounded to float once), bitwise
  // the same as K step_tracking calls at those times, with K error samples. Throws
  // std::invalid_argument for K outside 1..1024 and as step_tracking does.
  void rollout_tracking(const TrajectoryBatch& refs, float t0, const dyn::Se3Gains<float>& gains,
                        float dt, int substeps, int control_steps, dyn::Integrator integ,
                        bool track_error = true);
  // Open loop: rotor commands w_cmd (4 x n SoA, on this backend's memory) held for substeps.
  void step_open_loop(const float* w_cmd, float dt, int substeps, dyn::Integrator integ);

  // Per-env position-error accumulators (max, sum of squares, count of samples).
  std::vector<float> error_max() const { return err_max_.to_host(); }
  std::vector<float> error_sq_sum() const { return err_sq_.to_host(); }
  int64_t error_samples() const { return samples_; }

  // CUDA register budget of the step kernel: at least this many blocks of 256 threads per SM
  // (1 = the compiler's choice, 149 registers; 2 = 128 registers, the default: 1.5x faster on an
  // H200 at 1e7 envs; 3 = 80 registers, spills; bench_dynamics --min-blocks times them side by
  // side). Throws std::invalid_argument outside 1..3. Results do not depend on it.
  void set_cuda_min_blocks(int blocks);
  int cuda_min_blocks() const { return cuda_min_blocks_; }

  static constexpr int kMaxControlSteps = 1024;  // the rollouts' K

  // Bytes one env moves per launch (state read + write, params read, error read + write),
  // whatever the launch's control steps.
  static int64_t bytes_per_env_launch(bool track_error);

 private:
  Backend backend_;
  int64_t n_;
  Buffer<float> state_;
  Buffer<dyn::QuadParams<float>> params_;
  Buffer<float> err_max_, err_sq_;
  Buffer<dyn::FlatOutput<float>> ref_seq_;  // rollout_controlled's references, kept between calls
  int64_t samples_ = 0;
  int cuda_min_blocks_ = 2;
  void launch(const dyn::QuadBatchStep& body) const;
  void track(const char* api, const TrajectoryBatch& refs, float t0,
             const dyn::Se3Gains<float>& gains, float dt, int substeps, int control_steps,
             dyn::Integrator integ, bool track_error);
  // the launch body with this batch's buffers; the caller sets the reference or the commands
  dyn::QuadBatchStep step_body(float dt, int substeps, dyn::Integrator integ, bool track_error);
};

}  // namespace aerobatch
