// A ceiling for the batched edge checker (bench_plan): the same field evaluations without the
// sphere trace's serial chain. Edge i is sampled at `count` points evenly spaced on it, each
// independent of the others, so the loads match the checker's in number, world and locality but
// can all be in flight at once. The checker's rate against this one says how much of its time is
// the field's memory traffic and how much is the dependent stride chain and lane divergence.
#pragma once

#include <cstdint>

#include "host/backend.h"
#include "kernels/esdf/grid.h"
#include "planners/edge_check.h"

namespace aerobatch::bench {

// counts[i] samples on edge i when fixed_count == 0, else fixed_count on every edge; out[i] is the
// sum of the samples (so none can be optimised away). Every pointer in `backend`'s memory.
void gather_field_along_edges(Backend backend, const EsdfBatchView& worlds,
                              const EdgeBatchView& edges, const int32_t* counts,
                              int32_t fixed_count, float* out);

}  // namespace aerobatch::bench
