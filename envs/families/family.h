// One entry point over the families: each world's scenario (start and goal) and whether a voxel
// is occupied. Start and goal are kept clear by construction: no voxel centre within
// clearance + 1.5 voxels of them is occupied, which leaves the interpolated field there at least
// `clearance_m` (trilinear reads mix centres up to sqrt(3)/2 voxel away, and the surface lies half
// a voxel before a centre).
#pragma once

#include "envs/families/boxes.h"
#include "envs/families/forest.h"
#include "envs/families/maze.h"
#include "envs/families/window.h"
#include "envs/families/world_spec.h"

namespace aerobatch {

struct Scenario {
  Vec3 start_m, goal_m;
};

AB_HD_INLINE float clamp_between(float v, float lo, float hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}

// Start and goal of world k. Offsets are the prototype's where it had one (empty: (2,2,4) to
// (36,36,8), forest: (2,2,5) to (36,36,5), window: (4,15,6) to (34,15,6) on its grids).
AB_HD_INLINE Scenario family_scenario(const WorldSpec& w, uint64_t /*world*/) {
  const Vec3 lo = w.low_m(), hi = w.high_m();
  const float mid_y = grid_middle_m(w.origin_m.y, w.shape.ny, w.resolution_m);
  const float mid_z = grid_middle_m(w.origin_m.z, w.shape.nz, w.resolution_m);
  Scenario s;
  switch (w.family) {
    case Family::kEmpty:
      s.start_m = lo + make_vec3(2.0f, 2.0f, 4.0f);
      s.goal_m = hi - make_vec3(3.5f, 3.5f, 3.5f);
      break;
    case Family::kForest:
      s.start_m = make_vec3(lo.x + 2.0f, lo.y + 2.0f, lo.z + 5.0f);
      s.goal_m = make_vec3(hi.x - 3.5f, hi.y - 3.5f, lo.z + 5.0f);
      break;
    case Family::kWindow:
      s.start_m = make_vec3(lo.x + 4.0f, mid_y, mid_z);
      s.goal_m = make_vec3(hi.x - 5.5f, mid_y, mid_z);
      break;
    case Family::kBoxes: {
      const float street = 0.5f * w.boxes.street_m;
      const float period = w.boxes.block_m + w.boxes.street_m;
      // the farthest street crossing inside the grid
      const float gx = lo.x + street + period * floorf((hi.x - lo.x - street) / period);
      const float gy = lo.y + street + period * floorf((hi.y - lo.y - street) / period);
      s.start_m = make_vec3(lo.x + street, lo.y + street, lo.z + 2.0f);
      s.goal_m = make_vec3(gx, gy, lo.z + 2.0f);
      break;
    }
    case Family::kMaze: {
      const float c = w.maze.cell_m;
      const int32_t nx = maze_cells(hi.x - lo.x, w.maze), ny = maze_cells(hi.y - lo.y, w.maze);
      s.start_m = make_vec3(lo.x + 0.5f * c, lo.y + 0.5f * c, mid_z);
      s.goal_m = make_vec3(lo.x + (float(nx) - 0.5f) * c, lo.y + (float(ny) - 0.5f) * c, mid_z);
      break;
    }
  }
  // never closer to the grid's faces than the clearance
  const float m = w.clearance_m;
  s.start_m = make_vec3(clamp_between(s.start_m.x, lo.x + m, hi.x - m),
                        clamp_between(s.start_m.y, lo.y + m, hi.y - m),
                        clamp_between(s.start_m.z, lo.z + m, hi.z - m));
  s.goal_m = make_vec3(clamp_between(s.goal_m.x, lo.x + m, hi.x - m),
                       clamp_between(s.goal_m.y, lo.y + m, hi.y - m),
                       clamp_between(s.goal_m.z, lo.z + m, hi.z - m));
  return s;
}

// What a world's geometry draws once for all its voxels (the window's centre), so that a
// generator that evaluates many voxels of one world does not draw it again for each.
struct WorldDraws {
  Vec3 window_centre;
};
AB_HD_INLINE WorldDraws family_world_draws(const WorldSpec& w, uint64_t world) {
  WorldDraws d;
  if (w.family == Family::kWindow) d.window_centre = window_centre(w, world);
  return d;
}

// draws: the world's family_world_draws, or null: drawn here. The same occupancy either way.
AB_HD_INLINE bool family_geometry_occupied(const WorldSpec& w, uint64_t world, Vec3 p,
                                           const WorldDraws* draws = nullptr) {
  switch (w.family) {
    case Family::kEmpty: return false;
    case Family::kForest: return forest_occupied(w, world, p);
    case Family::kWindow:
      return draws ? window_occupied_at(w, draws->window_centre, p) : window_occupied(w, world, p);
    case Family::kBoxes: return boxes_occupied(w, world, p);
    case Family::kMaze: return maze_occupied(w, world, p);
  }
  return false;
}

// Keep-out radius around start and goal (see the file comment).
AB_HD_INLINE float scenario_keep_out_m(const WorldSpec& w) {
  return w.clearance_m + 1.5f * w.resolution_m;
}

// Families whose occupancy is a property of the ground point (x, y) and a rule in z (vertical
// trees, buildings standing on the ground, full-height maze walls): a batch's generation
// evaluates them once per voxel column instead of once per voxel.
AB_HD_INLINE bool family_has_columns(const WorldSpec& w) {
  return w.family == Family::kForest || w.family == Family::kBoxes || w.family == Family::kMaze;
}
// Column (x, y) of world k of such a family: 1 or 0 (occupied) for forest and maze, the
// building's top (boxes_column_top) for boxes.
AB_HD_INLINE float family_column(const WorldSpec& w, uint64_t world, float x, float y) {
  switch (w.family) {
    case Family::kForest: return forest_column_occupied(w, world, x, y) ? 1.0f : 0.0f;
    case Family::kBoxes: return boxes_column_top(w, world, x, y);
    default: break;  // the maze: no other family has columns (family_has_columns)
  }
  return maze_occupied(w, world, make_vec3(x, y, 0.0f)) ? 1.0f : 0.0f;  // walls span every z
}
// The geometry at p from its column's entry: the family's own rule in z, so the same as
// family_geometry_occupied at p.
AB_HD_INLINE bool family_occupied_given_column(const WorldSpec& w, Vec3 p, float column) {
  switch (w.family) {
    case Family::kForest: return forest_occupied_given_column(w, p, column != 0.0f);
    case Family::kBoxes: return boxes_occupied_given_column(w, p, column);
    default: return column != 0.0f;  // maze
  }
}

// Whether point p lies in one of the scenario's keep-out balls (kept free of obstacles).
AB_HD_INLINE bool in_keep_out(const WorldSpec& w, const Scenario& s, Vec3 p) {
  const float r = scenario_keep_out_m(w);
  const Vec3 ds = p - s.start_m, dg = p - s.goal_m;
  return dot(ds, ds) < r * r || dot(dg, dg) < r * r;
}

// The occupancy of voxel (i, j, k): free in the keep-out balls, else the family's geometry.
// test_keep_out false: the caller knows the voxel's row meets no keep-out ball
// (row_meets_keep_out); draws as for family_geometry_occupied.
AB_HD_INLINE bool family_occupied(const WorldSpec& w, uint64_t world, const Scenario& s, int32_t i,
                                  int32_t j, int32_t k, bool test_keep_out = true,
                                  const WorldDraws* draws = nullptr) {
  const Vec3 p = w.voxel_centre_m(i, j, k);
  return !(test_keep_out && in_keep_out(w, s, p)) && family_geometry_occupied(w, world, p, draws);
}

// The same for a family with columns from the voxel's column's family_column entry: the same
// occupancy (Worlds.ColumnTablesGiveThePerVoxelRule); test_keep_out as there.
AB_HD_INLINE bool family_occupied_from_column(const WorldSpec& w, const Scenario& s, int32_t i,
                                              int32_t j, int32_t k, float column,
                                              bool test_keep_out = true) {
  const Vec3 p = w.voxel_centre_m(i, j, k);
  return !(test_keep_out && in_keep_out(w, s, p)) && family_occupied_given_column(w, p, column);
}

// False only where no voxel of row (j, k) lies in a keep-out ball, by in_keep_out's own test:
// its squared distance (x^2 + y^2) + z^2 rounds to at least y^2 + z^2, rounding being monotone and
// x^2 >= 0, so y^2 + z^2 >= r^2 rules out every x. A generator may then skip the test on the row.
AB_HD_INLINE bool row_meets_keep_out(const WorldSpec& w, const Scenario& s, int32_t j, int32_t k) {
  const Vec3 p = w.voxel_centre_m(0, j, k);
  const float r = scenario_keep_out_m(w);
  const float sy = p.y - s.start_m.y, sz = p.z - s.start_m.z;
  const float gy = p.y - s.goal_m.y, gz = p.z - s.goal_m.z;
  return sy * sy + sz * sz < r * r || gy * gy + gz * gz < r * r;
}

}  // namespace aerobatch
