#include "envs/vehicles/trajectory_batch.h"

#include <stdexcept>

namespace aerobatch {

namespace {

std::vector<int64_t> identity(size_t n) {
  std::vector<int64_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = int64_t(i);
  return v;
}

}  // namespace

TrajectoryBatch::TrajectoryBatch(Backend backend,
                                 const std::vector<MinSnapTrajectory>& trajectories)
    : TrajectoryBatch(backend, trajectories, identity(trajectories.size())) {}

TrajectoryBatch::TrajectoryBatch(Backend backend,
                                 const std::vector<MinSnapTrajectory>& trajectories,
                                 const std::vector<int64_t>& which)
    : backend_(backend), n_(int64_t(which.size())) {
  for (int64_t w : which)
    if (w < 0 || w >= int64_t(trajectories.size()))
      throw std::out_of_range("TrajectoryBatch: trajectory index out of range");
  for (const MinSnapTrajectory& t : trajectories) {
    if (t.durations.empty() || t.start_times.size() != t.durations.size() + 1)
      throw std::invalid_argument("TrajectoryBatch: every trajectory needs >= 1 segment");
    if (int32_t(t.durations.size()) > max_segments_) max_segments_ = int32_t(t.durations.size());
    if (t.total_time() > longest_s_) longest_s_ = t.total_time();
  }
  const int64_t n = n_, S = max_segments_;
  // unused segment slots stay zero; their times repeat the end so a scan never enters them
  std::vector<float> coeff(size_t(4 * S * 8 * n), 0.0f), t_start(size_t((S + 1) * n), 0.0f);
  std::vector<int32_t> n_seg(size_t(n), 0);
  for (int64_t i = 0; i < n; ++i) {
    const MinSnapTrajectory& t = trajectories[size_t(which[size_t(i)])];
    const int64_t m = int64_t(t.durations.size());
    n_seg[size_t(i)] = int32_t(m);
    for (int64_t k = 0; k <= S; ++k)
      t_start[size_t(k * n + i)] = float(t.start_times[size_t(k < m ? k : m)]);
    for (int axis = 0; axis < 4; ++axis)
      for (int64_t k = 0; k < m; ++k)
        for (int j = 0; j < 8; ++j)
          coeff[size_t(((axis * S + k) * 8 + j) * n + i)] =
              float(t.coeffs[size_t(axis)][size_t(8 * k + j)]);
  }
  coeff_ = buffer_from_host(backend, coeff);
  t_start_ = buffer_from_host(backend, t_start);
  n_segments_ = buffer_from_host(backend, n_seg);
}

}  // namespace aerobatch
