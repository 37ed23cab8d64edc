// RRT*'s near set: the radius r(n) of the ball, k(n) of the k-nearest variant, and the exact
// k-nearest selection.
//
// RRT* radius r(n) = min(eta, gamma_scale * gamma* * (log n / n)^(1/3)), gamma* = (2 (1 +
// 1/d))^(1/d) (mu / zeta_3)^(1/d), d = 3, zeta_3 = 4 pi / 3 (Karaman and Frazzoli 2011; OMPL's
// form). mu is the problem's free volume with the sampling box's volume as a floor
// (planners/rrt.h): the proof only needs the radius at least the threshold, so a larger mu is safe.
// log and cbrt are det_log / det_cbrt (kernels/core/det_math.h), bitwise equal on CPU and GPU.
//
// k-nearest RRT* (k_nearest with rewire): the near set is the k(n) nodes nearest the new point
// instead of the ball, k(n) = ceil(k_scale * e (1 + 1/d) log n), d = 3, n as for the radius (OMPL's
// k_rrt = e + e/d; Karaman and Frazzoli's journal bound, FACTS.md, is 2^(d+1) = 16 times larger:
// k_scale = 17.6 gives it). Ties in distance go to the lower index, so the set is a function of the
// tree; it is processed in index order like the ball, and is not capped by eta. k is capped at the
// tree size only: the set lives in the env's near buffers (max_nodes entries, allocated with the
// tree), selected by a max-heap of k slots there (one pass, O(n log k)), so no k needs per-thread
// memory; a warp shares the pass (below).
#pragma once

#include <cstdint>

#include "kernels/core/det_math.h"
#include "kernels/core/host_device.h"
#include "kernels/core/sampling.h"
#include "planners/warp_ops.h"

namespace aerobatch {

constexpr double kDetE = 2.71828182845904523536;

// gamma* of RRT* in 3-D for free volume mu (m^3), with det_cbrt.
AB_HD_INLINE double rrt_gamma_star(double mu_m3) {
  const double zeta3 = 4.0 * kDetPi / 3.0;
  return det_cbrt(2.0 * (1.0 + 1.0 / 3.0)) * det_cbrt(mu_m3 / zeta3);
}

// r(n) = min(eta, gamma * (log n / n)^(1/3)), gamma = gamma_scale * gamma*; n >= 1.
AB_HD_INLINE float rrt_star_radius(double gamma, int32_t n, float eta_m) {
  const double dn = double(n);
  const double r = gamma * det_cbrt(det_log(dn) / dn);
  return r < double(eta_m) ? float(r) : eta_m;
}

// rrt_star_radius for one plan, bit for bit, with the logs and cube roots skipped where the cap
// decides. log n / n falls for n >= 3, so where gamma^3 log(m) / m >= eta^3 (1 + 1e-12) holds at
// some m >= 3 it holds for every n in [3, m] (exactly; its computed form errs by 1e-15 relative),
// and there gamma (log n / n)^(1/3) >= eta (1 + 3e-13): a margin far above det_log's and det_cbrt's
// errors, so the formula returns eta. capped_through is the largest such m, found once a plan by
// bisection (2 where none). On the prototype's maps (eta 2 m) it holds past n = 18,000.
struct RrtStarRadius {
  double gamma = 0.0;
  float eta_m = 0.0f;
  int32_t capped_through = 2;
  AB_HD_INLINE float operator()(int32_t n) const {
    return n >= 3 && n <= capped_through ? eta_m : rrt_star_radius(gamma, n, eta_m);
  }
};

AB_HD_INLINE bool rrt_star_cap_holds(double gamma_cubed, double bound, int32_t m) {
  const double dm = double(m);
  return gamma_cubed * (det_log(dm) / dm) >= bound;
}

AB_HD_INLINE RrtStarRadius rrt_star_radius_for(double gamma, float eta_m) {
  RrtStarRadius r;
  r.gamma = gamma;
  r.eta_m = eta_m;
  const double e = double(eta_m), g3 = gamma * gamma * gamma;
  const double bound = e * e * e * (1.0 + 1e-12);
  if (!rrt_star_cap_holds(g3, bound, 3)) return r;  // also NaN
  int32_t lo = 3, hi = 2147483647;                  // the cap holds at lo
  if (rrt_star_cap_holds(g3, bound, hi)) {
    r.capped_through = hi;
    return r;
  }
  while (hi - lo > 1) {
    const int32_t mid = lo + (hi - lo) / 2;
    if (rrt_star_cap_holds(g3, bound, mid))
      lo = mid;
    else
      hi = mid;
  }
  r.capped_through = lo;
  return r;
}

// k(n) = ceil(k_scale * e (1 + 1/3) * log n) for n >= 1, in double with det_log.
AB_HD_INLINE int32_t rrt_star_k(double k_scale, int32_t n) {
  const double v = k_scale * (kDetE * (1.0 + 1.0 / 3.0)) * det_log(double(n));
  if (!(v > 0.0)) return 0;
  if (!(v < 2147483647.0)) return 2147483647;
  int32_t k = int32_t(v);
  if (double(k) < v) ++k;
  return k;
}

// The k nearest of nodes 0..n-1 (coordinates x, y, z at base + i * ns) to p by squared distance,
// the lower index first on equal distances. Writes them in increasing index order to idx and their
// distances to dist (slot s at base + s * ns; the first k slots double as a heap while selecting)
// and returns min(k, n); *kth_d2 gets the largest squared distance in the set (0 when empty).
// Every lane of `team` calls it and gets the same results.
//
// A team splits the pass over nodes k..n-1: its lanes take the distances of team.size() nodes at
// once and only the nodes below the heap's top as it stands then (every other node would be
// turned away by the one-lane pass too: the top only falls) go to the leader, who offers them to
// the heap in index order. That is the one-lane pass's sequence of heap operations, so the slots
// are bitwise a one-thread team's. With nodes in random order about k ln(n / k) reach the leader,
// some 150 of 4000 at k = 30, against all 4000 passing through one lane before.
template <class Team>
AB_HD_INLINE int32_t select_k_nearest(const Team& team, const float* x, const float* y,
                                      const float* z, int64_t base, int64_t ns, int32_t n, Vec3 p,
                                      int32_t k, int32_t* idx, float* dist, float* kth_d2) {
  auto d2_of = [&](int32_t i) {
    const int64_t o = base + i * ns;
    const float dx = x[o] - p.x, dy = y[o] - p.y, dz = z[o] - p.z;
    return dx * dx + dy * dy + dz * dz;
  };
  *kth_d2 = 0.0f;
  if (k <= 0 || n <= 0) return 0;
  const bool lead = team.leader();
  if (k >= n) {  // the whole (small) tree: the leader alone
    float kth = 0.0f;
    if (lead)
      for (int32_t i = 0; i < n; ++i) {
        const float d2 = d2_of(i);
        idx[base + i * ns] = i;
        dist[base + i * ns] = sampling_detail::sqrt_rn(d2);
        if (d2 > kth) kth = d2;
      }
    *kth_d2 = team.broadcast(kth);
    team.sync();
    return n;
  }
  // slot h holds (dist = d2, idx); a max-heap by (d2, index) while selecting, then by index
  auto greater = [&](int32_t a, int32_t b, bool by_index) {
    const int32_t ia = idx[base + a * ns], ib = idx[base + b * ns];
    if (by_index) return ia > ib;
    const float da = dist[base + a * ns], db = dist[base + b * ns];
    return da > db || (da == db && ia > ib);
  };
  auto swap_slots = [&](int32_t a, int32_t b) {
    const int64_t oa = base + a * ns, ob = base + b * ns;
    const float td = dist[oa];
    dist[oa] = dist[ob];
    dist[ob] = td;
    const int32_t ti = idx[oa];
    idx[oa] = idx[ob];
    idx[ob] = ti;
  };
  auto sift_down = [&](int32_t h, int32_t m, bool by_index) {
    for (;;) {
      const int32_t l = 2 * h + 1, r = l + 1;
      int32_t top = h;
      if (l < m && greater(l, top, by_index)) top = l;
      if (r < m && greater(r, top, by_index)) top = r;
      if (top == h) return;
      swap_slots(h, top);
      h = top;
    }
  };
  const int32_t step = team.size(), lane = team.lane();
  for (int32_t i = lane; i < k; i += step) {
    dist[base + i * ns] = d2_of(i);
    idx[base + i * ns] = i;
  }
  team.sync();
  if (lead)
    for (int32_t h = k / 2 - 1; h >= 0; --h) sift_down(h, k, false);
  for (int32_t c0 = k; c0 < n; c0 += step) {
    const int32_t i = c0 + lane;
    const float d2 = i < n ? d2_of(i) : 0.0f;
    team.sync();  // the leader's heap as it stands
    // i is larger than every index in the heap, so it enters only at a strictly smaller distance
    uint32_t below_top = team.ballot(i < n && d2 < dist[base]);
    if (below_top != 0u) team.sync();  // every lane has read the top before the leader moves it
    for (; below_top != 0u; below_top &= below_top - 1u) {  // those lanes in lane (index) order
      const int32_t src = lowest_bit32(below_top);
      const float d2_c = team.shfl(d2, src);
      if (lead && d2_c < dist[base]) {
        dist[base] = d2_c;
        idx[base] = c0 + src;
        sift_down(0, k, false);
      }
    }
  }
  float kth = 0.0f;
  if (lead) {
    kth = dist[base];
    // heapsort the k slots by index (the order the ball is processed in), distances to metres
    for (int32_t h = k / 2 - 1; h >= 0; --h) sift_down(h, k, true);
    for (int32_t end = k - 1; end > 0; --end) {
      swap_slots(0, end);
      sift_down(0, end, true);
    }
    for (int32_t s = 0; s < k; ++s)
      dist[base + s * ns] = sampling_detail::sqrt_rn(dist[base + s * ns]);
  }
  *kth_d2 = team.broadcast(kth);
  team.sync();
  return k;
}

}  // namespace aerobatch
