// Minimum-snap trajectories: piecewise 7th-order polynomials per axis (x, y, z, yaw) through
// waypoints, rest to rest (velocity, acceleration and jerk zero at both ends), with continuity of
// derivatives 1..6 at interior waypoints. With those constraints the system is square
// (8 M equations for M segments) and its solution is the minimum of the integral of snap squared
// (the Euler-Lagrange condition makes the optimum C6 with free interior derivatives). Solved per
// axis in double on the host by dense Gaussian elimination with partial pivoting, in the
// normalised time tau = t / T_k of each segment (conditioning independent of the durations).
//
// Time allocation: each segment gets the duration of a trapezoidal velocity profile (rest to
// rest) over its length under v_max and a_max, times `time_scale` (the polynomial's peak speed is
// 2.1875 L / T on a single rest-to-rest segment, so time_scale ~ 1.5 keeps it near v_max).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "kernels/core/host_device.h"
#include "kernels/dynamics/flatness.h"

namespace aerobatch {

// Solves A x = b (A row-major n x n) in place by Gaussian elimination with partial pivoting.
// Throws std::runtime_error when A is singular to working precision.
std::vector<double> solve_dense(std::vector<double> A, std::vector<double> b, int n);

// Coefficients of one axis through `points` (size M + 1) with durations T (size M), rest to
// rest: 8 per segment, c[8k + j] multiplies tau^j on segment k.
std::vector<double> min_snap_axis(const std::vector<double>& points, const std::vector<double>& T);

// Rest-to-rest trapezoid time for length L.
double trapezoid_time(double L, double v_max, double a_max);

struct MinSnapTrajectory {
  std::vector<double> durations;              // M
  std::vector<double> start_times;            // M + 1 (last = total)
  std::array<std::vector<double>, 4> coeffs;  // x, y, z, yaw; 8 M each
  double total_time() const { return start_times.empty() ? 0.0 : start_times.back(); }
  // value and derivatives 0..4 of axis a at time t (clamped to [0, total]).
  void eval_axis(int a, double t, double out[5]) const;
  // Flat outputs at t (yaw cos/sin computed on the host).
  dyn::FlatOutput<double> flat(double t) const;
};

// waypoints: M + 1 >= 2 points; yaw: empty (zero yaw) or one per waypoint.
MinSnapTrajectory min_snap_through(const std::vector<std::array<double, 3>>& waypoints,
                                   const std::vector<double>& yaw, double v_max, double a_max,
                                   double time_scale = 1.5);

// Device-callable evaluation over a batch of single-axis polynomials stored SoA: coefficient j
// of segment k of trajectory b at coeff[(k * 8 + j) * n_traj + b]. Horner in normalised time.
template <class T>
struct PolyBatchView {
  const T* coeff;
  int64_t n_traj;
  AB_HD_INLINE void eval(int64_t b, int k, T tau, T inv_dur, T out[5]) const {
    T c[8];
    for (int j = 0; j < 8; ++j) c[j] = coeff[(int64_t(k) * 8 + j) * n_traj + b];
    T scale = T(1);
    for (int r = 0; r < 5; ++r) {
      T acc = T(0);
      for (int j = 7; j >= r; --j) {
        T f = T(1);
        for (int m = 0; m < r; ++m) f = f * T(j - m);
        acc = acc * tau + f * c[j];
      }
      out[r] = acc * scale;
      scale = scale * inv_dur;
    }
  }
};

}  // namespace aerobatch
