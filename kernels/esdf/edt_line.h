// The two kinds of 1-D pass of the exact separable Euclidean distance transform, on one line.
//
// Everything is integer: squared distances in voxel units. The transform is therefore exact and
// any implementation (CPU, GPU, fused or not) gives the same integers, hence the same floats.
//
// Signed fields need two transforms: outside (seeds = occupied voxels, read at free voxels) and
// inside (seeds = free voxels, read at occupied voxels). A voxel only ever needs the one of its
// own class, and the other is zero there at every stage, so one value per voxel is stored: the
// squared distance "to the other class", with the class taken from the occupancy.
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"

namespace aerobatch {

// First pass, on a line of occupancy: for every position, the squared distance along the line to
// the nearest position of the other class, or `no_seed` where the line has none. Two sweeps.
// `occ(u)` returns true for occupied; `put(u, value)` stores the result.
template <class Occ, class Put>
AB_HD_INLINE void edt_first_pass(int32_t m, int32_t no_seed, const Occ& occ, const Put& put) {
  // forward sweep: distance to the nearest other-class position at or before u
  int32_t last_occupied = -1, last_free = -1;
  for (int32_t u = 0; u < m; ++u) {
    const bool o = occ(u);
    if (o)
      last_occupied = u;
    else
      last_free = u;
    const int32_t other = o ? last_free : last_occupied;
    const int32_t d = other < 0 ? -1 : u - other;
    put(u, d < 0 ? no_seed : d * d);
  }
  // backward sweep: keep the nearer of the two sides
  int32_t next_occupied = -1, next_free = -1;
  for (int32_t u = m - 1; u >= 0; --u) {
    const bool o = occ(u);
    if (o)
      next_occupied = u;
    else
      next_free = u;
    const int32_t other = o ? next_free : next_occupied;
    if (other >= 0) {
      const int32_t d = other - u;
      put.min_with(u, d * d);
    }
  }
}

// edt_first_pass's occupancy and output for a line of bytes (nonzero = occupied) and of int32
// values, both contiguous.
struct ByteLineOccupied {
  const uint8_t* line;
  AB_HD_INLINE bool operator()(int32_t u) const { return line[u] != 0; }
};
struct Int32LinePut {
  int32_t* line;
  AB_HD_INLINE void operator()(int32_t u, int32_t v) const { line[u] = v; }
  AB_HD_INLINE void min_with(int32_t u, int32_t v) const { line[u] = v < line[u] ? v : line[u]; }
};

// floor(a / b) for b > 0 (C++ division truncates toward zero).
AB_HD_INLINE int32_t floor_div(int32_t a, int32_t b) {
  const int32_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

// Entries of the envelope stack below, one uint32 each: a parabola's apex, the first position
// where it is lowest, and how f at the apex is had. EnvelopeEntry16 packs apex | start << 16
// (m <= 65535) and reads f at the apex again; EnvelopeEntry8 packs apex | start << 8 | f << 16
// (m <= 255, f <= 0xFFFF), so that the fill never reads f: a caller may then overwrite f's storage
// with the results as they are put.
struct EnvelopeEntry16 {
  static AB_HD_INLINE uint32_t pack(int32_t a, int32_t x, int32_t) {
    return uint32_t(a) | (uint32_t(x) << 16);
  }
  static AB_HD_INLINE int32_t apex(uint32_t e) { return int32_t(e & 0xFFFFu); }
  static AB_HD_INLINE int32_t start(uint32_t e) { return int32_t(e >> 16); }
  template <class F>
  static AB_HD_INLINE int32_t value(uint32_t e, const F& f) {
    return f(apex(e));
  }
};
struct EnvelopeEntry8 {
  static AB_HD_INLINE uint32_t pack(int32_t a, int32_t x, int32_t fa) {
    return uint32_t(a) | (uint32_t(x) << 8) | (uint32_t(fa) << 16);
  }
  static AB_HD_INLINE int32_t apex(uint32_t e) { return int32_t(e & 0xFFu); }
  static AB_HD_INLINE int32_t start(uint32_t e) { return int32_t((e >> 8) & 0xFFu); }
  template <class F>
  static AB_HD_INLINE int32_t value(uint32_t e, const F&) {
    return int32_t(e >> 16);
  }
};

// Later passes, on one line: out(u) = min_p f(p) + (u - p)^2 over 0 <= p < m, by Meijster's
// integer lower envelope (Meijster, Roerdink and Hesselink 2000), linear in m. The envelope stack
// holds an Entry per parabola at stack[q * stack_stride]. Results are clamped to `no_seed` so
// no-seed values stay bounded. `f(p)` reads the previous pass; `put(u, value)` writes this one.
template <class Entry = EnvelopeEntry16, class F, class Put>
AB_HD_INLINE void edt_envelope_pass(int32_t m, int32_t no_seed, const F& f, uint32_t* stack,
                                    int32_t stack_stride, const Put& put) {
  const auto entry = [&](int32_t q) { return stack[q * stack_stride]; };
  const auto push = [&](int32_t q, int32_t a, int32_t x, int32_t fa) {
    stack[q * stack_stride] = Entry::pack(a, x, fa);
  };
  // scan: build the lower envelope left to right
  int32_t q = 0;
  push(0, 0, 0, f(0));
  for (int32_t u = 1; u < m; ++u) {
    const int32_t fu = f(u);
    // pop parabolas that u's parabola is below at their own starting point
    while (q >= 0) {
      const uint32_t e = entry(q);
      const int32_t a = Entry::apex(e), x = Entry::start(e);
      if ((x - a) * (x - a) + Entry::value(e, f) <= (x - u) * (x - u) + fu) break;
      --q;
    }
    if (q < 0) {
      q = 0;
      push(0, u, 0, fu);
    } else {
      // first integer position where u's parabola is strictly lowest
      const uint32_t e = entry(q);
      const int32_t a = Entry::apex(e);
      const int32_t w = 1 + floor_div(u * u - a * a + fu - Entry::value(e, f), 2 * (u - a));
      if (w < m) {
        ++q;
        push(q, u, w, fu);
      }
    }
  }
  // fill, right to left
  for (int32_t u = m - 1; u >= 0; --u) {
    const uint32_t e = entry(q);
    const int32_t a = Entry::apex(e);
    const int32_t v = (u - a) * (u - a) + Entry::value(e, f);
    put(u, v < no_seed ? v : no_seed);
    if (u == Entry::start(e)) --q;
  }
}

// Both classes' later pass on one line, run by run. For a position inside a maximal run of one
// class, no position beyond the run's bounding voxels can be nearer than those voxels, which are
// of the other class and so read 0 in this class's field. Each run's envelope therefore needs only
// the run and its two neighbours: about m positions in all instead of one envelope per class
// over the whole line (2m). `occupied(p)` gives the class, `value(p)` the previous pass's value
// (read only inside runs), `put(u, occupied, value)` stores the result.
template <class Entry = EnvelopeEntry16, class Occ, class Val, class Put>
AB_HD_INLINE void edt_envelope_pass_by_runs(int32_t m, int32_t no_seed, const Occ& occupied,
                                            const Val& value, uint32_t* stack, int32_t stack_stride,
                                            const Put& put) {
  int32_t a = 0;
  while (a < m) {
    const bool cls = occupied(a);
    int32_t b = a;
    while (b + 1 < m && occupied(b + 1) == cls) ++b;
    const int32_t lo = a > 0 ? a - 1 : a, hi = b + 1 < m ? b + 1 : b;
    edt_envelope_pass<Entry>(
        hi - lo + 1, no_seed,
        [&](int32_t p) {
          const int32_t x = lo + p;
          return (x < a || x > b) ? 0 : value(x);
        },
        stack, stack_stride,
        [&](int32_t u, int32_t v) {
          const int32_t x = lo + u;
          if (x >= a && x <= b) put(x, cls, v);
        });
    a = b + 1;
  }
}

// A squared distance in voxels^2 and the class of its voxel to signed metres, with the half-voxel
// surface correction: obstacles are cubes, so the surface is half a voxel nearer than the nearest
// other-class centre, on both sides. Voxels of a world with no other-class voxel read the cap.
AB_HD_INLINE float signed_distance_m(int32_t squared, bool occupied, int32_t no_seed,
                                     float resolution_m, float cap_m) {
  if (squared >= no_seed) return occupied ? -cap_m : cap_m;
  const float d = (sqrtf(float(squared)) - 0.5f) * resolution_m;
  return occupied ? -d : d;
}

}  // namespace aerobatch
