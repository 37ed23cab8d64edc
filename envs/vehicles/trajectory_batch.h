// A batch of per-env minimum-snap trajectories on a backend, in the layout the batched step reads
// (kernels/dynamics/trajectory_batch.h). Built once on the host from double-precision solutions;
// each coefficient and segment time is rounded to float once.
#pragma once

#include <cstdint>
#include <vector>

#include "host/backend.h"
#include "host/buffer.h"
#include "kernels/dynamics/trajectory_batch.h"
#include "planners/trajectory/min_snap.h"

namespace aerobatch {

class TrajectoryBatch {
 public:
  // One trajectory per env; each needs at least one segment. Throws std::invalid_argument
  // otherwise.
  TrajectoryBatch(Backend backend, const std::vector<MinSnapTrajectory>& trajectories);
  // Env i flies trajectories[which[i]] (stored per env all the same). Throws std::out_of_range
  // for an index outside `trajectories`.
  TrajectoryBatch(Backend backend, const std::vector<MinSnapTrajectory>& trajectories,
                  const std::vector<int64_t>& which);

  int64_t size() const { return n_; }
  int32_t max_segments() const { return max_segments_; }
  Backend backend() const { return backend_; }
  double longest_duration_s() const { return longest_s_; }
  dyn::TrajectoryBatchView view() const {
    return {coeff_.data(), t_start_.data(), n_segments_.data(), n_, max_segments_};
  }

 private:
  Backend backend_;
  int64_t n_ = 0;
  int32_t max_segments_ = 0;
  double longest_s_ = 0.0;
  Buffer<float> coeff_, t_start_;
  Buffer<int32_t> n_segments_;
};

}  // namespace aerobatch
