// Event logs of chosen envs, host side: which problems of a plan_batch call log and how many
// records each keeps (plan_batch's overload in planners/rrt.h takes the request and returns one
// PlanEventLog per logged problem). The records and their meaning: planners/plan_events_kernel.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "kernels/core/vec3.h"
#include "planners/plan_events_kernel.h"
#include "planners/rrt_kernel.h"

namespace aerobatch {

struct PlanEventRequest {
  std::vector<int64_t> problems;  // indices into plan_batch's problems, each at most once
  int32_t capacity = 0;           // records kept per logged problem; 0: default_event_capacity
};

// The tree a logged run ended with, node by node (what replaying its complete log rebuilds).
struct PlanTree {
  std::vector<Vec3> position;
  std::vector<int32_t> parent;  // -1 for the root
  std::vector<float> cost;
};

struct PlanEventLog {
  int64_t problem = -1;           // index into plan_batch's problems
  int32_t capacity = 0;           // records the buffer could keep
  int64_t produced = 0;           // records the run produced
  std::vector<PlanEvent> events;  // the first min(produced, capacity), in order
  PlanTree final_tree;
  int64_t dropped() const { return produced - int64_t(events.size()); }
  bool complete() const { return dropped() == 0; }
};

constexpr int32_t kMaxEventCapacity = 1 << 26;  // records per logged problem (about 3 GB)

// 4 (iterations + 1) + 64 records: one per iteration and root, with room for rewires and best
// changes (RRT* on the prototype's maps at 4000 iterations rewires fewer than 2 nodes an
// iteration).
int32_t default_event_capacity(const PlannerParams& params);
int32_t event_capacity(const PlanEventRequest& request, const PlannerParams& params);

// "node", "rewire", "best", "blocked", "duplicate" ("?" for anything else).
const char* plan_event_type_name(int32_t type);

// Throws InputError for a problem index outside 0..n_problems-1, a repeated index or a capacity
// outside 0..kMaxEventCapacity.
void validate_event_request(const PlanEventRequest& request, int64_t n_problems);

// Backend bytes the logs of `request` add to a plan_batch call.
uint64_t plan_events_bytes(const PlanEventRequest& request, const PlannerParams& params);

}  // namespace aerobatch
