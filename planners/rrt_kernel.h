// The RRT family for one env, as an AB_HD function object run over a batch by parallel_for:
// RRT, RRT* (rewire) and Informed RRT* (rewire + informed) are one implementation with flags.
// One independent tree per env; the body runs one env's planner to completion. No allocation and
// no std containers inside: trees are structure-of-arrays buffers (n_envs x max_nodes) owned by the
// host (planners/rrt.h), addressed as node * node_stride + env * env_stride (env-major on the CPU
// for cache locality, node-major on the GPU so a warp's envs coalesce; arithmetic is identical).
//
// Per iteration: (1) sample: while no node lies in the goal region, with probability goal_bias the
// goal (as OMPL does: once one does, a goal sample only re-adds a point already reached, a wasted
// iteration: 5 % of them here, worth 0.17 to 0.25 m of RRT*'s mean cost at 4000 iterations against
// OMPL's planner in the same process, bench/RESULTS.md); else, once a solution of cost c exists and
// `informed` is set, uniform in the informed prolate spheroid; else uniform in the box of voxel
// centres. The draw that decides is taken either way, so the stream does not shift. (2) nearest
// node (squared distance, lowest index on ties): the brute-force answer, found among the nodes of
// the 3 x 3 x 3 grid cells around the sample where that is provably the same
// (planners/node_grid.h), by a scan of every node otherwise. (3) steer: at most eta toward the
// sample. (4) edge check nearest -> new (planners/edge_trace.h). With `rewire`: near set = nodes
// within r(n) of the new point, n = tree size including it; choose the cheapest free parent among
// them (candidates taken by the cost through them, as OMPL does, so that only edges up to the
// first free one are checked), then rewire every near node whose cost drops through the new node
// (strictly, in index order), with costs of the rewired subtree recomputed from their parents
// (child lists, stackless traversal).
//
// The informed set: planners/informed_set.h. The near set (the r(n) ball or the k(n) nearest):
// planners/near_set.h. Teams (one thread or a warp per env): planners/plan_team.h.
//
// Solution: a node within goal_tolerance_m of the goal; the cost is the path length to that node
// (the best such node after each iteration; ties keep the lowest index).
//
// Event log (planners/plan_events_kernel.h): envs with a slot record what each iteration did;
// recording only stores, so a logged env's result is bitwise the one it has unlogged.
//
// Random numbers: RandomStream{problem.seed, kPurposePlanner}, counter index problem.stream_index,
// draw = a running block counter of this env: a result depends only on (problem, params, world),
// never on the batch, the thread count or the backend.
#pragma once

#include <cstdint>

#include "kernels/core/det_math.h"
#include "kernels/core/host_device.h"
#include "kernels/core/philox.h"
#include "kernels/core/sampling.h"
#include "kernels/core/vec3.h"
#include "kernels/esdf/grid.h"
#include "kernels/trace/esdf_field.h"
#include "planners/edge_trace.h"
#include "planners/informed_set.h"
#include "planners/near_set.h"
#include "planners/node_grid.h"
#include "planners/plan_events_kernel.h"
#include "planners/plan_team.h"
#include "planners/plan_types.h"

namespace aerobatch {

constexpr uint32_t kPurposePlanner = 0x504C414Eu;  // "PLAN"

// An edge of the planner's, through the one-cell memo where asked: the same result either way.
template <bool kMemo, class Field>
AB_HD_INLINE EdgeCheckResult plan_edge(const Field& f, Vec3 a, Vec3 b, float clearance,
                                       int32_t max_steps) {
  if constexpr (kMemo)
    return check_edge(CellMemoOf<Field>(f), a, b, clearance, max_steps);
  else
    return check_edge(f, a, b, clearance, max_steps);
}

// Near-set edge checks a chunk at a time. RRT*'s two loops over the near set each check an edge
// only where it would lower a cost when its turn comes: the parent loop takes its candidates by
// the cost through them and stops at the first free one (next_parent_candidates), the rewiring
// loop takes the near nodes in index order. A team checks team.size() of them at once: each lane
// one candidate of the chunk that the loop may ask for (in the rewiring loop, one that lowers the
// cost as it stands at the chunk's start: costs only drop as the loop runs); the loop then replays
// the chunk in order, every lane alike, and takes each verdict it asks for from the lane that made
// it, counting the check only then. Verdicts, counts and choices are the one-at-a-time loop's; a
// team of one checks exactly what that loop asks for. A warp traces up to 32 near edges side by
// side instead of one after another.
struct NearChecks {
  int32_t verdict = -1;  // this lane's check: -1 none, 0 blocked, 1 free
  int32_t samples = 0;

  template <bool kMemo, class Field>
  AB_HD_INLINE void check(const Field& f, Vec3 a, Vec3 b, float clearance, int32_t max_steps) {
    const EdgeCheckResult r = plan_edge<kMemo>(f, a, b, clearance, max_steps);
    verdict = r.free ? 1 : 0;
    samples = r.samples;
  }
  // the verdict on edge a-b, the chunk's candidate `slot`, counted in *st; every lane calls it
  template <bool kMemo, class Team, class Field>
  AB_HD_INLINE bool free(const Team& team, int32_t slot, const Field& f, Vec3 a, Vec3 b,
                         float clearance, int32_t max_steps, PlanStats* st) const {
    int32_t v = team.shfl(verdict, slot);
    int32_t n = team.shfl(samples, slot);
    if (v < 0) {  // not checked at the chunk's start (see above: cannot happen); checked now
      const EdgeCheckResult r = plan_edge<kMemo>(f, a, b, clearance, max_steps);
      v = r.free ? 1 : 0;
      n = r.samples;
    }
    ++st->edge_checks;
    st->distance_queries += n;
    return v == 1;
  }
};

// The tree scans: lane l of the team takes node c + l of chunk c; visit(i, d2) is called on every
// lane for every slot (i >= n past the end, with d2 = kNoCost), so it may hold team collectives.
// kScanDepth chunks have their distances computed before any is visited. Depth 4 (every load of a
// batch issued before the near-buffer stores, which the compiler must assume alias the tree)
// took the warp kernel from 128 to 150 registers, 16 to 12 warps an SM, and was 9 % slower on an
// H100 (10.33 s against 9.49 s for the 120,000 plans, bench/RESULTS.md); on the CPU it changed
// nothing. So 1: the plain loop.
constexpr int32_t kScanDepth = 1;

template <class Team, class D2, class Visit>
AB_HD_INLINE void scan_nodes(const Team& team, int32_t n, const D2& d2_of, const Visit& visit) {
  const int32_t step = team.size();
  for (int32_t c0 = 0; c0 < n; c0 += kScanDepth * step) {
    float d2[kScanDepth];
    AB_UNROLL
    for (int32_t u = 0; u < kScanDepth; ++u) {
      const int32_t i = c0 + u * step + team.lane();
      d2[u] = i < n ? d2_of(i) : kNoCost;
    }
    AB_UNROLL
    for (int32_t u = 0; u < kScanDepth; ++u) visit(c0 + u * step + team.lane(), d2[u]);
  }
}

struct TreeView {
  float *x, *y, *z, *cost;
  int32_t *parent, *first_child, *next_sibling;
  int32_t* goal_ids;  // the nodes in the goal region, in the order they were added
  int32_t* near_idx;
  float* near_d;
  int64_t node_stride, env_stride;
  NodeGridView grid;  // disabled (null): every scan is brute force
};

// The grid indexes the tree once it has this many nodes, and again each time this many were
// added since (planners/node_grid.h); below it a brute-force scan is as cheap.
constexpr int32_t kNodeGridMinNodes = 128;
constexpr int32_t kNodeGridRebuildEvery = 64;

struct RrtBody {
  EsdfBatchView worlds;
  const PlanProblem* problems;
  PlannerParams params;
  TreeView tree;
  PlanStats* stats;
  Vec3* waypoints;        // n_envs x max_waypoints
  HistoryEntry* history;  // n_envs x max_history
  PlanEventSink events;   // empty unless some env logs
  // Optional, per env: 0 RRT, 1 RRT*, 2 Informed RRT* (PlannerKind's values) replacing params'
  // rewire and informed flags, so planners can share a launch (the sweep runs a map's cells
  // together). Null: params' flags for every env.
  const int32_t* variant = nullptr;
  // Near-set edges checked at once by a team (NearChecks): 0 = the team's size; 1 = one at a
  // time (the form before NearChecks, kept to time against: AEROBATCH_NEAR_CHECKS=serial).
  int32_t near_chunk = 0;

  AB_HD void operator()(int64_t e) const {
    if (params.cell_memo)
      run<true>(e, SoloTeam{});
    else
      run<false>(e, SoloTeam{});
  }

  // kMemo: params.cell_memo, fixed at compile time so that the plain kernel keeps its registers
  template <bool kMemo, class Team>
  AB_HD void run(int64_t e, const Team& team) const {
    using namespace sampling_detail;
    const PlanProblem pr = problems[e];
    PlannerParams P = params;
    if (variant) {
      P.rewire = variant[e] != 0;
      P.informed = variant[e] == 2;
    }
    const EsdfEnvField<> field = esdf_env_field<>(worlds, pr.world);
    const float clearance = P.robot_radius_m + P.margin_m;
    const TreeView& T = tree;
    const int64_t base = e * T.env_stride;
    const int64_t ns = T.node_stride;
    const NodeGridGeom geom = node_grid_geom(pr.box_lo_m, pr.box_hi_m, P.eta_m);
    const int32_t chunk_size =
        near_chunk > 0 && near_chunk < team.size() ? near_chunk : team.size();
    const bool use_grid = T.grid.enabled() && geom.usable;
    const int64_t cell_base = e * int64_t(kNodeGridMaxCells + 1);
    int32_t n_indexed = 0;  // nodes 0..n_indexed-1 are in the grid
    PlanStats st;
    const float tol = P.goal_tolerance_m;
    const Vec3 goal = pr.goal_m;
    const int32_t ev_slot = events.slot_of(e);
    int64_t n_ev = 0;
    // followers count events like the leader but never write them
    PlanEventSink sink = events;
    if (!team.leader()) sink.capacity = 0;
    const bool lead = team.leader();
    float last_history = kNoCost;  // the cost last pushed to the anytime history

    // root
    int32_t n = 1;
    const Vec3 sg = pr.start_m - goal;
    const bool root_in_goal = dot(sg, sg) <= tol * tol;
    if (lead) {
      T.x[base] = pr.start_m.x;
      T.y[base] = pr.start_m.y;
      T.z[base] = pr.start_m.z;
      T.cost[base] = 0.0f;
      T.parent[base] = -1;
      T.first_child[base] = -1;
      T.next_sibling[base] = -1;
      if (use_grid) T.grid.node_cell[base] = node_grid_cell(geom, pr.start_m);
      if (root_in_goal) T.goal_ids[base] = 0;
    }
    int32_t n_goal = root_in_goal ? 1 : 0;
    team.sync();
    int32_t best = root_in_goal ? 0 : -1;
    float best_cost = best == 0 ? 0.0f : kNoCost;
    if (best == 0) {
      st.first_solution_iteration = 0;
      push_history(e, &st, 0, 0.0f, lead, &last_history);
    }
    if (ev_slot >= 0) {
      PlanEvent ev = make_plan_event(kEventNode, 0);
      ev.node = 0;
      ev.x = pr.start_m.x;
      ev.y = pr.start_m.y;
      ev.z = pr.start_m.z;
      sink.push(ev_slot, &n_ev, ev);
      if (best == 0) log_best(sink, ev_slot, &n_ev, 0, 0, 0.0f);
    }

    const double gamma = double(P.gamma_scale) * rrt_gamma_star(pr.mu_m3);
    const RrtStarRadius radius = rrt_star_radius_for(gamma, P.eta_m);
    const InformedFrame frame = informed_frame(pr.start_m, goal);
    const float c_min = frame.c_min;
    const RandomStream rs{pr.seed, kPurposePlanner};
    uint32_t draw = 0;
    const Vec3 lo = pr.box_lo_m, hi = pr.box_hi_m;
    const float box_volume = (hi.x - lo.x) * (hi.y - lo.y) * (hi.z - lo.z);

    for (int32_t it = 0; it < P.iterations; ++it) {
      if (P.stop_at_first && best >= 0) break;
      team.sync();  // every lane is done reading what this iteration overwrites (near buffers)
      st.iterations = it + 1;
      if (use_grid && n >= kNodeGridMinNodes && n - n_indexed >= kNodeGridRebuildEvery) {
        node_grid_rebuild(team, T.grid, geom, cell_base, base, ns, n, T.near_idx);
        n_indexed = n;
      }
      // (1) sample
      const Philox4x32Counter blk = rs.draw4(pr.stream_index, draw++);
      Vec3 xr;
      if (n_goal == 0 && uniform_float(blk.v[3]) < P.goal_bias) {  // goal region still empty
        xr = goal;
      } else if (P.informed && best >= 0) {
        const float c = best_cost >= c_min ? best_cost : best_cost + tol;  // see the top
        const float c2 = c * c - c_min * c_min;
        const float r1 = 0.5f * c, r2 = 0.5f * sqrt_rn(c2 > 0.0f ? c2 : 0.0f);
        // draw from the smaller of the two sets, reject by the other
        const float ellipsoid_volume = (4.0f / 3.0f) * 3.14159265f * r1 * r2 * r2;
        const bool from_spheroid = ellipsoid_volume <= box_volume;
        bool accepted = false;
        for (int32_t attempt = 0; attempt < kInformedAttempts && !accepted; ++attempt) {
          if (from_spheroid) {
            uint32_t used = 0;
            const Vec3 u = uniform_in_unit_ball(rs, pr.stream_index, draw, &used);
            draw += used;
            xr = spheroid_point(frame, c, u);
            accepted = inside(xr, lo, hi);
          } else {
            xr = uniform_in_box(lo, hi, rs.draw4(pr.stream_index, draw++));
            const Vec3 ds = xr - pr.start_m, dg = xr - goal;
            accepted = sqrt_rn(dot(ds, ds)) + sqrt_rn(dot(dg, dg)) <= c;
          }
        }
        if (!accepted) xr = uniform_in_box(lo, hi, rs.draw4(pr.stream_index, draw++));
      } else {
        xr = uniform_in_box(lo, hi, blk);
      }
      // (2) nearest. With the RRT* ball, the same pass also gathers the ball of radius r(n + 1)
      // around x_rand: when x_rand is not steered (x_new == x_rand, most iterations once the
      // tree is dense), that is the near set of x_new, bit for bit, and its own scan is skipped.
      const bool ball = P.rewire && !P.k_nearest;
      const float r_ball = ball ? radius(n + 1) : 0.0f;
      const float r2_ball = r_ball * r_ball;
      int32_t near_i = 0;
      float best_d2 = kNoCost;
      int32_t n_ball = 0;  // nodes within r_ball of x_rand, in the near buffers in index order
      const auto d2_xr = [&](int32_t i) { return dist2(i, base, ns, xr); };
      // the grid first: its answer stands where node_grid.h's conditions prove it exact
      bool found = false;
      if (n_indexed > 0) {
        node_grid_visit(team, T.grid, geom, cell_base, base, ns, n_indexed, n, xr, -1, 1, kNoCost,
                        d2_xr, [&](int32_t i, float d2) {
                          if (pair_less(d2, i, best_d2, near_i)) {
                            best_d2 = d2;
                            near_i = i;
                          }
                          if (ball) gather_ball(team, i, n, d2, r2_ball, base, ns, &n_ball);
                        });
        team.min_pair(&best_d2, &near_i);
        const float reach = node_grid_reach(geom, xr);
        float d = sqrt_rn(best_d2);
        found = d < reach;
        if (!found) {
          // the next ring of cells (x_rand is then farther than a cell, so steered: no ball)
          node_grid_visit(team, T.grid, geom, cell_base, base, ns, n_indexed, n, xr, 1, 2, kNoCost,
                          d2_xr, [&](int32_t i, float d2) {
                            if (pair_less(d2, i, best_d2, near_i)) {
                              best_d2 = d2;
                              near_i = i;
                            }
                          });
          team.min_pair(&best_d2, &near_i);
          d = sqrt_rn(best_d2);
          // ring 2's nodes lie beyond reach(1) > eta, so x_rand is steered; checked all the same
          found = d < node_grid_reach(geom, xr, 2) && d > P.eta_m;
        }
        // the ball of x_rand is used only when x_rand is not steered
        if (found && ball && !(d > P.eta_m))
          found = r_ball < reach &&
                  node_grid_sort_near(team, T.near_idx, T.near_d, base, ns, n_ball, n);
        if (!found) {
          near_i = 0;
          best_d2 = kNoCost;
          n_ball = 0;
          team.sync();  // the scan below rewrites the near buffers
        }
      }
      if (!found) {
        // brute force, in index order within each lane (ties keep the lowest index), the ball
        // compacted in index order
        const auto nearer = [&](int32_t i, float d2) {
          if (d2 < best_d2) {
            best_d2 = d2;
            near_i = i;
          }
        };
        if (ball) {
          scan_nodes(team, n, d2_xr, [&](int32_t i, float d2) {
            nearer(i, d2);
            gather_ball(team, i, n, d2, r2_ball, base, ns, &n_ball);
          });
        } else {
          scan_nodes(team, n, d2_xr, nearer);
        }
        team.min_pair(&best_d2, &near_i);
      }
      const float d_near = sqrt_rn(best_d2);
      if (!(d_near > 0.0f)) {
        if (ev_slot >= 0) log_miss(sink, ev_slot, &n_ev, kEventDuplicate, it + 1, near_i, xr);
        continue;
      }
      // (3) steer
      const Vec3 xn = node(near_i, base, ns);
      const Vec3 x_new = d_near > P.eta_m ? xn + (xr - xn) * (P.eta_m / d_near) : xr;
      // (4) edge check
      if (!edge_free<kMemo>(field, xn, x_new, clearance, &st)) {
        if (ev_slot >= 0) log_miss(sink, ev_slot, &n_ev, kEventBlocked, it + 1, near_i, x_new);
        continue;
      }
      const Vec3 dn = x_new - xn;
      int32_t parent = near_i;
      float c_new = T.cost[base + near_i * ns] + sqrt_rn(dot(dn, dn));
      int32_t n_near = 0;
      float near_r = 0.0f;  // for the log: the radius, or the k-th near distance
      if (P.rewire && P.k_nearest) {
        const int32_t k = rrt_star_k(double(P.k_scale), n + 1);
        float kth_d2 = 0.0f;
        n_near = select_k_nearest(team, T.x, T.y, T.z, base, ns, n, x_new, k < n ? k : n,
                                  T.near_idx, T.near_d, &kth_d2);
        if (ev_slot >= 0) near_r = sqrt_rn(kth_d2);
      } else if (P.rewire && !(d_near > P.eta_m)) {
        n_near = n_ball;  // x_new is x_rand: its ball was gathered with the nearest node
        near_r = r_ball;
        team.sync();
      } else if (P.rewire) {
        const float r2 = r2_ball;
        near_r = r_ball;
        const auto d2_new = [&](int32_t i) { return dist2(i, base, ns, x_new); };
        bool gathered = false;
        if (n_indexed > 0) {
          node_grid_visit(
              team, T.grid, geom, cell_base, base, ns, n_indexed, n, x_new, -1, 1, kNoCost, d2_new,
              [&](int32_t i, float d2) { gather_ball(team, i, n, d2, r2, base, ns, &n_near); });
          gathered = r_ball < node_grid_reach(geom, x_new) &&
                     node_grid_sort_near(team, T.near_idx, T.near_d, base, ns, n_near, n);
          if (!gathered) {
            n_near = 0;
            team.sync();
          }
        }
        // compacted in index order
        if (!gathered)
          scan_nodes(team, n, d2_new, [&](int32_t i, float d2) {
            gather_ball(team, i, n, d2, r2, base, ns, &n_near);
          });
        team.sync();
      }
      if (P.rewire) {
        // The cheapest free parent: the candidates by the cost through them, a chunk at a time
        // (NearChecks), until one is free. The index-order loop that checks every candidate still
        // below the best cost found ends with the same parent (the free candidate of least (cost,
        // slot)) but checks 4 to 20 % more edges at 4000 iterations (bench/RESULTS.md).
        const float c_nearest = c_new;
        float last_c = -1.0f;  // before every candidate: costs are >= 0
        int32_t last_k = -1;
        for (bool free_found = false; !free_found;) {
          int32_t k_mine = -1;
          const int32_t got = next_parent_candidates(team, base, ns, n_near, near_i, c_nearest,
                                                     chunk_size, &last_c, &last_k, &k_mine);
          NearChecks chunk;
          if (k_mine >= 0)
            chunk.check<kMemo>(field, node(T.near_idx[base + k_mine * ns], base, ns), x_new,
                               clearance, params.max_trace_steps);
          for (int32_t slot = 0; slot < got && !free_found; ++slot) {
            const int32_t k = team.shfl(k_mine, slot);
            const int32_t j = T.near_idx[base + k * ns];
            if (chunk.free<kMemo>(team, slot, field, node(j, base, ns), x_new, clearance,
                                  params.max_trace_steps, &st)) {
              parent = j;
              c_new = T.cost[base + j * ns] + T.near_d[base + k * ns];
              free_found = true;
            }
          }
          if (got < chunk_size) break;
        }
      }
      // add the node
      const int32_t id = n++;
      const int64_t o = base + id * ns;
      const Vec3 dg = x_new - goal;
      const bool new_in_goal = dot(dg, dg) <= tol * tol;
      team.sync();
      if (lead) {
        T.x[o] = x_new.x;
        T.y[o] = x_new.y;
        T.z[o] = x_new.z;
        T.cost[o] = c_new;
        T.parent[o] = parent;
        T.first_child[o] = -1;
        T.next_sibling[o] = T.first_child[base + parent * ns];
        T.first_child[base + parent * ns] = id;
        if (use_grid) T.grid.node_cell[o] = node_grid_cell(geom, x_new);
        if (new_in_goal) T.goal_ids[base + n_goal * ns] = id;
      }
      if (new_in_goal) ++n_goal;
      team.sync();
      const int32_t best_before = best;
      const float best_cost_before = best_cost;
      if (ev_slot >= 0) {
        PlanEvent ev = make_plan_event(kEventNode, it + 1);
        ev.node = id;
        ev.parent = parent;
        ev.aux = near_i;
        ev.n_near = n_near;
        ev.x = x_new.x;
        ev.y = x_new.y;
        ev.z = x_new.z;
        ev.cost = c_new;
        ev.radius = near_r;
        sink.push(ev_slot, &n_ev, ev);
      }
      bool rescan = false;
      if (new_in_goal && c_new < best_cost) {
        best = id;
        best_cost = c_new;
      }
      if (P.rewire) {
        for (int32_t k0 = 0; k0 < n_near; k0 += chunk_size) {
          // the chunk's candidates as the costs stand now: rewiring only lowers costs, so every
          // edge the in-order loop below asks for is among them
          NearChecks chunk;
          const int32_t k_mine = k0 + team.lane();
          if (team.lane() < chunk_size && k_mine < n_near) {
            const int32_t j = T.near_idx[base + k_mine * ns];
            if (j != parent && c_new + T.near_d[base + k_mine * ns] < T.cost[base + j * ns])
              chunk.check<kMemo>(field, x_new, node(j, base, ns), clearance,
                                 params.max_trace_steps);
          }
          const int32_t k_end = k0 + chunk_size < n_near ? k0 + chunk_size : n_near;
          for (int32_t k = k0; k < k_end; ++k) {
            const int32_t j = T.near_idx[base + k * ns];
            if (j == parent) continue;
            const float c = c_new + T.near_d[base + k * ns];
            if (!(c < T.cost[base + j * ns])) continue;
            if (!chunk.free<kMemo>(team, k - k0, field, x_new, node(j, base, ns), clearance,
                                   params.max_trace_steps, &st))
              continue;
            if (ev_slot >= 0) {
              PlanEvent ev = make_plan_event(kEventRewire, it + 1);
              ev.node = j;
              ev.parent = id;
              ev.aux = T.parent[base + j * ns];
              ev.cost = c;
              sink.push(ev_slot, &n_ev, ev);
            }
            team.sync();  // every lane has read j's old cost
            if (lead) reparent(j, id, base, ns, c);
            team.sync();  // later near nodes may lie in j's subtree: read their new costs
            ++st.rewires;
            rescan = true;
          }
        }
      }
      if (rescan) {
        // the smallest (cost, index) over the old best and every goal node: costs only drop
        for (int32_t k = team.lane(); k < n_goal; k += team.size()) {
          const int32_t i = T.goal_ids[base + k * ns];
          const float c = T.cost[base + i * ns];
          if (pair_less(c, i, best_cost, best)) {
            best_cost = c;
            best = i;
          }
        }
        team.min_pair(&best_cost, &best);
      }
      if (ev_slot >= 0 && (best != best_before || best_cost != best_cost_before))
        log_best(sink, ev_slot, &n_ev, it + 1, best, best_cost);
      if (best >= 0 && best_cost < last_history) {
        if (st.first_solution_iteration < 0) st.first_solution_iteration = it + 1;
        push_history(e, &st, it + 1, best_cost, lead, &last_history);
      }
    }
    st.nodes = n;
    if (!lead) return;
    if (best >= 0) {
      st.success = 1;
      st.cost_m = best_cost;
      int32_t len = 0;
      for (int32_t i = best; i >= 0; i = T.parent[base + i * ns]) ++len;
      const int32_t keep = len < P.max_waypoints ? len : P.max_waypoints;
      st.path_truncated = len > keep ? 1 : 0;
      st.n_waypoints = keep;
      int32_t depth = len - 1;  // position of node i counted from the start
      Vec3* wp = waypoints + e * int64_t(P.max_waypoints);
      for (int32_t i = best; i >= 0; i = T.parent[base + i * ns], --depth)
        if (depth < keep) wp[depth] = node(i, base, ns);
    }
    stats[e] = st;
    if (ev_slot >= 0) sink.produced[ev_slot] = n_ev;
  }

 private:
  AB_HD_INLINE Vec3 node(int32_t i, int64_t base, int64_t ns) const {
    const int64_t o = base + i * ns;
    return make_vec3(tree.x[o], tree.y[o], tree.z[o]);
  }
  // Node i (of n, at squared distance d2) joins the near buffers when d2 <= r2: slot *n_in plus
  // its rank among the team's members of this chunk, so the set stays in index order.
  template <class Team>
  AB_HD_INLINE void gather_ball(const Team& team, int32_t i, int32_t n, float d2, float r2,
                                int64_t base, int64_t ns, int32_t* n_in) const {
    const bool in = i < n && d2 <= r2;
    int32_t count = 0;
    const int32_t slot = *n_in + team.rank_of(in, &count);
    if (in) {
      tree.near_idx[base + slot * ns] = i;
      tree.near_d[base + slot * ns] = sampling_detail::sqrt_rn(d2);
    }
    *n_in += count;
  }
  AB_HD_INLINE float dist2(int32_t i, int64_t base, int64_t ns, Vec3 p) const {
    const int64_t o = base + i * ns;
    const float dx = tree.x[o] - p.x, dy = tree.y[o] - p.y, dz = tree.z[o] - p.z;
    return dx * dx + dy * dy + dz * dz;
  }
  AB_HD_INLINE static bool inside(Vec3 p, Vec3 lo, Vec3 hi) {
    return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
  }
  template <bool kMemo, class Field>
  AB_HD_INLINE bool edge_free(const Field& f, Vec3 a, Vec3 b, float clearance,
                              PlanStats* st) const {
    const EdgeCheckResult r = plan_edge<kMemo>(f, a, b, clearance, params.max_trace_steps);
    ++st->edge_checks;
    st->distance_queries += r.samples;
    return r.free;
  }
  AB_HD_INLINE static void log_best(const PlanEventSink& sink, int32_t slot, int64_t* n_ev,
                                    int32_t it, int32_t node_i, float cost) {
    PlanEvent ev = make_plan_event(kEventBest, it);
    ev.node = node_i;
    ev.cost = cost;
    sink.push(slot, n_ev, ev);
  }
  AB_HD_INLINE static void log_miss(const PlanEventSink& sink, int32_t slot, int64_t* n_ev,
                                    int32_t type, int32_t it, int32_t nearest, Vec3 p) {
    PlanEvent ev = make_plan_event(type, it);
    ev.aux = nearest;
    ev.x = p.x;
    ev.y = p.y;
    ev.z = p.z;
    sink.push(slot, n_ev, ev);
  }
  // *last = cost: the history's last entry, kept in a register rather than read back
  AB_HD_INLINE void push_history(int64_t e, PlanStats* st, int32_t it, float cost, bool write,
                                 float* last) const {
    if (params.max_history < 1) return;
    *last = cost;
    int32_t slot = st->n_history;
    if (slot >= params.max_history) {
      slot = params.max_history - 1;
      st->history_truncated = 1;
    } else {
      ++st->n_history;
    }
    if (write) history[e * int64_t(params.max_history) + slot] = HistoryEntry{it, cost};
  }
  // The parent loop's next chunk: near slots k, other than the nearest node's, whose cost through
  // them c = cost(j) + |j - x_new| is below c_nearest (the cost through the nearest node), in
  // (c, k) order after (*last_c, *last_k). Lane s gets the s-th in *k_mine (-1 past the last);
  // returns how many there are and moves (*last_c, *last_k) to the last. One min-pair scan of the
  // near set each: the loop mostly stops within its first chunk, and a chunk of a warp is seldom
  // full.
  template <class Team>
  AB_HD_INLINE int32_t next_parent_candidates(const Team& team, int64_t base, int64_t ns,
                                              int32_t n_near, int32_t near_i, float c_nearest,
                                              int32_t chunk_size, float* last_c, int32_t* last_k,
                                              int32_t* k_mine) const {
    const TreeView& T = tree;
    int32_t got = 0;
    for (; got < chunk_size; ++got) {
      float bc = kNoCost;
      int32_t bk = INT32_MAX;
      for (int32_t k = team.lane(); k < n_near; k += team.size()) {
        const int32_t j = T.near_idx[base + k * ns];
        if (j == near_i) continue;
        const float c = T.cost[base + j * ns] + T.near_d[base + k * ns];
        if (c < c_nearest && pair_less(*last_c, *last_k, c, k) && pair_less(c, k, bc, bk)) {
          bc = c;
          bk = k;
        }
      }
      team.min_pair(&bc, &bk);
      if (bk == INT32_MAX) break;
      if (team.lane() == got) *k_mine = bk;
      *last_c = bc;
      *last_k = bk;
    }
    return got;
  }

  // j's parent becomes p with cost c; the subtree below j gets its costs recomputed
  AB_HD_INLINE void reparent(int32_t j, int32_t p, int64_t base, int64_t ns, float c) const {
    const TreeView& T = tree;
    const int32_t old = T.parent[base + j * ns];
    // unlink j from old's child list
    int32_t* link = &T.first_child[base + old * ns];
    while (*link != j) link = &T.next_sibling[base + *link * ns];
    *link = T.next_sibling[base + j * ns];
    T.parent[base + j * ns] = p;
    T.next_sibling[base + j * ns] = T.first_child[base + p * ns];
    T.first_child[base + p * ns] = j;
    T.cost[base + j * ns] = c;
    // stackless pre-order walk of j's subtree
    int32_t cur = T.first_child[base + j * ns];
    while (cur >= 0) {
      const int32_t par = T.parent[base + cur * ns];
      const Vec3 d = node(cur, base, ns) - node(par, base, ns);
      T.cost[base + cur * ns] = T.cost[base + par * ns] + sampling_detail::sqrt_rn(dot(d, d));
      if (T.first_child[base + cur * ns] >= 0) {
        cur = T.first_child[base + cur * ns];
        continue;
      }
      while (cur != j && T.next_sibling[base + cur * ns] < 0) cur = T.parent[base + cur * ns];
      if (cur == j) break;
      cur = T.next_sibling[base + cur * ns];
    }
  }
};

}  // namespace aerobatch
