// A uniform grid over an env's sampling box that prunes the planner's tree scans (nearest node,
// near ball) to the nodes of the 3 x 3 x 3 cells around the query, without changing any result.
//
// Exactness. The planner's answers are defined by brute force over every node: the nearest is the
// smallest (squared distance, index) pair, the ball every node with squared distance <= r^2 in
// index order, distances in float exactly as the brute-force scan computes them. The grid visits a
// subset of the nodes with the same arithmetic, so a visited node's distance is bit for bit the
// one brute force computes; what needs proof is that no unvisited node could be in the answer.
// Every node outside the visited cells lies at least reach(q) from q (node_grid_reach: the distance
// from q to the faces of the 3 x 3 x 3 block where a neighbour cell exists, less a slack covering
// float rounding in cell assignment and in the face positions), so: the grid's nearest is exact
// when its distance is below reach(q), and the ball is complete when r < reach(q). The caller
// checks both and falls back to the brute-force scan otherwise; the ball, gathered in visiting
// order, is sorted by index before use. Cells are at least the steering step eta wide (r <= eta),
// so the fallback is needed only when x_rand is farther than a cell from every node (early
// iterations).
//
// Layout. Nodes 0..n_indexed-1 are indexed: cell_start[c] .. cell_start[c + 1] delimits cell c's
// node ids in `sorted` (in index order within a cell). Nodes added since the last rebuild
// (n_indexed..n-1) are visited directly. node_cell[i] is node i's cell, stored when it is added.
// Rebuilds are a counting sort by one team (no atomics: a cell's counter has one writer at a time).
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/core/vec3.h"

namespace aerobatch {

constexpr int32_t kNodeGridMaxCells = 4096;  // per env: 16 KB of cell starts

struct NodeGridGeom {
  Vec3 lo;
  float h = 1.0f, inv_h = 1.0f;
  int32_t nx = 1, ny = 1, nz = 1;
  float slack = 0.0f;   // covers rounding in cell assignment and face positions
  bool usable = false;  // false for a box of non-finite or huge extent: scans stay brute force
  AB_HD_INLINE int32_t cells() const { return nx * ny * nz; }
};

struct NodeGridView {
  int32_t* cell_start = nullptr;  // (n_envs x (kNodeGridMaxCells + 1)), env-major
  int32_t* sorted = nullptr;      // per node, addressed like the tree
  int32_t* node_cell = nullptr;   // per node, addressed like the tree
  AB_HD_INLINE bool enabled() const { return cell_start != nullptr; }
};

namespace node_grid_detail {

AB_HD_INLINE int32_t axis_cells(float extent, float h) {
  return int32_t(extent / h) + 1;  // extent / h < 2^20 is ensured by the caller
}

AB_HD_INLINE int32_t clamp_cell(float t, int32_t n) {
  if (!(t >= 0.0f)) return 0;  // also NaN
  if (!(t < float(n))) return n - 1;
  const int32_t c = int32_t(t);
  return c < n ? c : n - 1;
}

}  // namespace node_grid_detail

// Cells of edge h >= max(1.01 eta, eta + 0.01 m) (so that h - slack > eta for any eta), grown by
// 1.25x until the box needs at most kNodeGridMaxCells of them.
AB_HD_INLINE NodeGridGeom node_grid_geom(Vec3 lo, Vec3 hi, float eta_m) {
  using node_grid_detail::axis_cells;
  NodeGridGeom g;
  g.lo = lo;
  const float ex = hi.x - lo.x > 0.0f ? hi.x - lo.x : 0.0f;
  const float ey = hi.y - lo.y > 0.0f ? hi.y - lo.y : 0.0f;
  const float ez = hi.z - lo.z > 0.0f ? hi.z - lo.z : 0.0f;
  float h = eta_m * 1.01f > eta_m + 0.01f ? eta_m * 1.01f : eta_m + 0.01f;
  const float emax = ex > ey ? (ex > ez ? ex : ez) : (ey > ez ? ey : ez);
  const float ax = lo.x < 0.0f ? -lo.x : lo.x, ay = lo.y < 0.0f ? -lo.y : lo.y,
              az = lo.z < 0.0f ? -lo.z : lo.z;
  const float amax = ax > ay ? (ax > az ? ax : az) : (ay > az ? ay : az);
  // a NaN anywhere reaches the sum (the extents above drop it)
  const float any = lo.x + lo.y + lo.z + hi.x + hi.y + hi.z + eta_m;
  if (!(any == any) || !(emax < 1.0e7f) || !(amax < 1.0e7f) || !(h < 1.0e7f)) return g;
  while (emax / h > 1048576.0f) h *= 1.25f;
  for (;;) {
    const int64_t c =
        int64_t(axis_cells(ex, h)) * int64_t(axis_cells(ey, h)) * int64_t(axis_cells(ez, h));
    if (c <= kNodeGridMaxCells) break;
    h *= 1.25f;
  }
  g.h = h;
  g.inv_h = 1.0f / h;
  g.nx = axis_cells(ex, h);
  g.ny = axis_cells(ey, h);
  g.nz = axis_cells(ez, h);
  // float rounding of p - lo, of the product by inv_h and of lo + k h is a few ulps of the
  // coordinates' magnitude; 1e-5 of it is far above that, 1 mm a floor
  g.slack = 1.0e-3f + 1.0e-5f * (amax + emax + h);
  g.usable = true;
  return g;
}

AB_HD_INLINE void node_grid_coords(const NodeGridGeom& g, Vec3 p, int32_t* cx, int32_t* cy,
                                   int32_t* cz) {
  using node_grid_detail::clamp_cell;
  *cx = clamp_cell((p.x - g.lo.x) * g.inv_h, g.nx);
  *cy = clamp_cell((p.y - g.lo.y) * g.inv_h, g.ny);
  *cz = clamp_cell((p.z - g.lo.z) * g.inv_h, g.nz);
}

AB_HD_INLINE int32_t node_grid_cell(const NodeGridGeom& g, Vec3 p) {
  int32_t cx, cy, cz;
  node_grid_coords(g, p, &cx, &cy, &cz);
  return (cz * g.ny + cy) * g.nx + cx;
}

// Every indexed node outside the (2 k + 1)^3 cells around q's cell is at least this far from q.
AB_HD_INLINE float node_grid_reach(const NodeGridGeom& g, Vec3 q, int32_t k = 1) {
  int32_t c[3];
  node_grid_coords(g, q, &c[0], &c[1], &c[2]);
  const float p[3] = {q.x, q.y, q.z}, lo[3] = {g.lo.x, g.lo.y, g.lo.z};
  const int32_t n[3] = {g.nx, g.ny, g.nz};
  float reach = 3.0e38f;
  for (int a = 0; a < 3; ++a) {
    // faces of the block: the lower one at cell c - k's low face, the upper one at c + k's high
    // face; beyond the grid's first or last cell there are no cells (nodes outside the box are
    // assigned to its border cells, inside the block)
    if (c[a] - k >= 1) {
      const float d = p[a] - (lo[a] + float(c[a] - k) * g.h);
      if (d < reach) reach = d;
    }
    if (c[a] + k <= n[a] - 2) {
      const float d = (lo[a] + float(c[a] + k + 1) * g.h) - p[a];
      if (d < reach) reach = d;
    }
  }
  return reach - g.slack;
}

// Indexes nodes 0..n-1 (their node_cell entries) into the grid of env e: a counting sort by
// cell, ids in index order within a cell. rank_scratch (per node, addressed like the tree) holds
// each node's rank within its cell between the passes; the planner lends its near-index buffer,
// which is free at the start of an iteration. Collective over the team; ends synced.
template <class Team>
AB_HD_INLINE void node_grid_rebuild(const Team& team, const NodeGridView& v, const NodeGridGeom& g,
                                    int64_t cell_base, int64_t base, int64_t ns, int32_t n,
                                    int32_t* rank_scratch) {
  const int32_t step = team.size(), lane = team.lane();
  const int32_t cells = g.cells();
  int32_t* start = v.cell_start + cell_base;
  // start[c + 1] counts cell c, then (after the prefix) holds its end, which is cell c + 1's
  // first slot; start[0] stays 0
  for (int32_t c = lane; c <= cells; c += step) start[c] = 0;
  team.sync();
  // a node's rank within its cell: the cell's count before its chunk (read by the lowest of the
  // chunk's lanes in that cell, which then adds them all) plus its rank among those lanes
  for (int32_t i0 = 0; i0 < n; i0 += step) {
    const int32_t i = i0 + lane;
    const int32_t key = i < n ? v.node_cell[base + i * ns] : -1;
    int32_t rank, count, leader;
    team.peers(key, &rank, &count, &leader);
    const int32_t before = key >= 0 && rank == 0 ? start[key + 1] : 0;
    const int32_t within = team.shfl(before, leader) + rank;
    if (key >= 0) {
      rank_scratch[base + i * ns] = within;
      if (rank == 0) start[key + 1] = before + count;
    }
    team.sync();
  }
  // inclusive prefix over the counts; a lane reads and writes only its own entries, so the
  // chunks need no syncs between them
  int32_t carry = 0;
  for (int32_t c0 = 0; c0 < cells; c0 += step) {
    const int32_t c = c0 + lane;
    const int32_t cnt = c < cells ? start[c + 1] : 0;
    const int32_t incl = team.inclusive_sum(cnt);
    if (c < cells) start[c + 1] = carry + incl;
    carry += team.shfl(incl, step - 1);
  }
  team.sync();
  // the scatter: no collectives (node i's lane is the one that wrote its rank)
  for (int32_t i = lane; i < n; i += step) {
    const int32_t key = v.node_cell[base + i * ns];
    v.sorted[base + (start[key] + rank_scratch[base + i * ns]) * ns] = i;
  }
  team.sync();
}

// Calls visit(i, d2) for the indexed nodes of the cells around q's cell at Chebyshev distance
// (in cells) above `inner` and at most `outer`, and, when inner < 0, for the nodes
// n_indexed..n-1 (so rings 0..1, then 2..2, visit each node once), d2 = squared distance to q
// computed as the brute-force scan does; every lane calls it equally often (slots past the end
// get i = n, d2 = kNoCost), so it may hold team collectives. d2_of(i) is the scan's distance
// function.
template <class Team, class D2, class Visit>
AB_HD_INLINE void node_grid_visit(const Team& team, const NodeGridView& v, const NodeGridGeom& g,
                                  int64_t cell_base, int64_t base, int64_t ns, int32_t n_indexed,
                                  int32_t n, Vec3 q, int32_t inner, int32_t outer, float no_cost,
                                  const D2& d2_of, const Visit& visit) {
  const int32_t step = team.size(), lane = team.lane();
  const int32_t* start = v.cell_start + cell_base;
  int32_t qx, qy, qz;
  node_grid_coords(g, q, &qx, &qy, &qz);
  // the block's cells, `step` at a time: lane l takes cell c0 + l and the team walks their nodes
  // flattened
  const int32_t side = 2 * outer + 1, block = side * side * side;
  for (int32_t c0 = 0; c0 < block; c0 += step) {
    const int32_t k = c0 + lane;
    const int32_t dx = k % side - outer, dy = (k / side) % side - outer,
                  dz = k / (side * side) - outer;
    const int32_t ax = dx < 0 ? -dx : dx, ay = dy < 0 ? -dy : dy, az = dz < 0 ? -dz : dz;
    const int32_t ring = ax > ay ? (ax > az ? ax : az) : (ay > az ? ay : az);
    const int32_t x = qx + dx, y = qy + dy, z = qz + dz;
    const bool valid =
        k < block && ring > inner && x >= 0 && x < g.nx && y >= 0 && y < g.ny && z >= 0 && z < g.nz;
    const int32_t c = valid ? (z * g.ny + y) * g.nx + x : 0;
    const int32_t s = valid ? start[c] : 0;
    const int32_t cnt = valid ? start[c + 1] - s : 0;
    const int32_t incl = team.inclusive_sum(cnt);
    const int32_t total = team.shfl(incl, step - 1);
    // flattened slot t of this lane's cell is sorted[s + t - (incl - cnt)]: one shuffle a slot
    const int32_t first_minus_excl = s - (incl - cnt);
    for (int32_t t0 = 0; t0 < total; t0 += step) {
      const int32_t t = t0 + lane;
      // the lane whose cell holds flattened slot t: the last one with inclusive sum <= t, plus 1
      const int32_t owner = team.segment_of(t, incl);
      const int32_t o_first = team.shfl(first_minus_excl, owner);
      const bool in = t < total;
      const int32_t i = in ? v.sorted[base + (o_first + t) * ns] : n;
      visit(i, in ? d2_of(i) : no_cost);
    }
  }
  if (inner >= 0) return;
  for (int32_t i0 = n_indexed; i0 < n; i0 += step) {
    const int32_t i = i0 + lane;
    visit(i < n ? i : n, i < n ? d2_of(i) : no_cost);
  }
}

// Sorts the first m near-buffer slots (ids of nodes 0..n-1 with their distances) by id. False
// where the team cannot (a warp sorts 64 at most); the caller then gathers the ball by brute force.
template <class Team>
AB_HD_INLINE bool node_grid_sort_near(const Team& team, int32_t* idx, float* dist, int64_t base,
                                      int64_t ns, int32_t m, int32_t n) {
  team.sync();  // the lanes' gathered slots are visible
  const bool ok = team.sort_pairs(idx, dist, base, ns, m, n);
  team.sync();
  return ok;
}

}  // namespace aerobatch
