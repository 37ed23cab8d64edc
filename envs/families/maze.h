// Maze geometry: square cells of cell_m with walls of wall_m on their boundaries, full height.
// Binary-tree maze: cell (a, b) opens its east wall or its north wall with probability 1/2 (only
// north on the last column, only east on the last row, neither in the last cell). Every cell is
// joined to the last one by exactly one route, so start and goal are always connected.
#pragma once

#include <cmath>

#include "envs/families/world_spec.h"
#include "kernels/core/philox.h"
#include "kernels/core/sampling.h"

namespace aerobatch {

AB_HD_INLINE int32_t maze_cells(float extent_m, const MazeParams& m) {
  return int32_t(floorf(extent_m / m.cell_m));
}

// Does cell (a, b) open east (true) or north (false)?
AB_HD_INLINE bool maze_opens_east(const WorldSpec& w, uint64_t world, int32_t a, int32_t b,
                                  int32_t cells_x, int32_t cells_y) {
  if (a == cells_x - 1) return false;
  if (b == cells_y - 1) return true;
  const RandomStream stream{w.seed, kPurposeMaze};
  return (stream.draw4(world, uint32_t(a) * 4096u + uint32_t(b)).v[0] & 1u) != 0;
}

AB_HD_INLINE bool maze_occupied(const WorldSpec& w, uint64_t world, Vec3 p) {
  const MazeParams& m = w.maze;
  const Vec3 lo = w.low_m(), hi = w.high_m();
  const int32_t nx = maze_cells(hi.x - lo.x, m), ny = maze_cells(hi.y - lo.y, m);
  const float lx = p.x - lo.x, ly = p.y - lo.y;
  const int32_t a = int32_t(floorf(lx / m.cell_m)), b = int32_t(floorf(ly / m.cell_m));
  if (a >= nx || b >= ny) return true;  // beyond the last whole cell: solid
  const float fx = lx - float(a) * m.cell_m, fy = ly - float(b) * m.cell_m;
  const float half = 0.5f * m.wall_m;
  const bool west = fx < half, east = fx >= m.cell_m - half;
  const bool south = fy < half, north = fy >= m.cell_m - half;
  if ((west || east) && (south || north)) return true;  // corner posts
  if (west) return a == 0 || !maze_opens_east(w, world, a - 1, b, nx, ny);
  if (east) return a == nx - 1 || !maze_opens_east(w, world, a, b, nx, ny);
  if (south) return b == 0 || maze_opens_east(w, world, a, b - 1, nx, ny);
  if (north) return b == ny - 1 || maze_opens_east(w, world, a, b, nx, ny);
  return false;
}

}  // namespace aerobatch
