// What a world family is asked to build: the family, its parameters (with the defaults documented
// in README "World families"), the grid and the seed. Trivially copyable: kernels take it by value.
//
// World k of a batch is a pure function of (spec, k): its random numbers come from the stream
// (spec.seed, family purpose) at index k, so it is the same whatever batch it is generated in.
#pragma once

#include <cstdint>

#include "kernels/core/vec3.h"
#include "kernels/esdf/grid.h"

namespace aerobatch {

enum class Family : int32_t { kEmpty = 0, kForest, kWindow, kBoxes, kMaze };

// Vertical cylinders, one per cell of a jittered grid (the prototype's forest).
struct ForestParams {
  float spacing_m = 3.5f;  // grid step; the prototype's "dense" is 3.5, "sparse" 6.0
  float first_x_m = 4.0f;  // first cell centre, from the grid's low corner
  float first_y_m = 2.0f;
  float margin_m = 1.5f;  // no cell centre beyond the high corner minus this
  float jitter_m = 0.8f;  // each centre moves uniformly within +- jitter in x and y
  float radius_min_m = 0.4f;
  float radius_max_m = 0.9f;
  float height_m = 12.0f;  // cylinders rise from the low z corner by this much
};

// A wall across x at the middle of the grid with one square window.
struct WindowParams {
  float wall_thickness_m = 0.5f;
  float window_half_m = 1.6f;  // the window is |y - wy| < half, |z - wz| < half
  float jitter_y_m = 4.0f;     // window centre moves uniformly within +- jitter about the middle
  float jitter_z_m = 1.0f;
};

// City blocks: a street grid; each block holds a building of random footprint and height.
struct BoxesParams {
  float block_m = 8.0f;
  float street_m = 3.0f;       // streets run along the low x and y edges and between blocks
  float fill = 0.8f;           // probability that a block is built
  float setback_max_m = 1.5f;  // each side of a building is set back uniformly in [0, max]
  float height_min_m = 2.0f;
  float height_max_m = 12.0f;
};

// A perfect maze of square cells with walls on the cell boundaries, full height (binary-tree
// construction: each cell opens north or east, chosen independently, so any voxel can be
// evaluated alone; its known bias is long corridors along the north and east edges).
struct MazeParams {
  float cell_m = 4.0f;
  float wall_m = 0.5f;
};

struct WorldSpec {
  Family family = Family::kEmpty;
  uint64_t seed = 0;
  GridShape shape{80, 80, 24};
  float resolution_m = 0.5f;
  Vec3 origin_m{0.0f, 0.0f, 0.0f};  // centre of voxel (0, 0, 0)
  float clearance_m = 1.0f;         // the scenario's start and goal have at least this clearance
  ForestParams forest;
  WindowParams window;
  BoxesParams boxes;
  MazeParams maze;

  AB_HD_INLINE Vec3 low_m() const { return origin_m; }
  AB_HD_INLINE Vec3 high_m() const {
    return origin_m +
           make_vec3(float(shape.nx - 1), float(shape.ny - 1), float(shape.nz - 1)) * resolution_m;
  }
  AB_HD_INLINE Vec3 voxel_centre_m(int32_t i, int32_t j, int32_t k) const {
    return origin_m + make_vec3(float(i), float(j), float(k)) * resolution_m;
  }
};

// Stream purposes: disjoint random numbers for each use of a seed.
enum RandomPurpose : uint32_t {
  kPurposeForest = 0x464F5245u,  // "FORE"
  kPurposeWindow = 0x57494E44u,  // "WIND"
  kPurposeBoxes = 0x424F5845u,   // "BOXE"
  kPurposeMaze = 0x4D415A45u,    // "MAZE"
};

}  // namespace aerobatch
