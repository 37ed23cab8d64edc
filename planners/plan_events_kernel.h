// The planner's event log, device side: fixed-size records written by the RRT body
// (planners/rrt_kernel.h) into a bounded buffer per logged env, in the same code path on every
// backend, so a log is bitwise the same on the CPU and the GPU. planners/plan_events.h is the host
// API; the README gives the JSON schema.
//
// An env logs only when the host gave it a slot; the others pay one branch on slot < 0. A slot's
// buffer holds `capacity` records; records past it are counted, not written, so a full log is an
// exact prefix and says how many records it lost (never truncated silently).
//
// Records, in the order they happen (iteration 0 is the root, then 1..iterations):
//   kEventNode      node added: node, parent (chosen), nearest (the node steered from), position,
//                   cost, radius (RRT* radius, or the k-th near distance with k_nearest; 0 for
//                   RRT) and n_near (near-set size; 0 for RRT)
//   kEventRewire    node's parent changes from old_parent to parent; cost is node's new cost
//                   (its descendants' costs follow: cost(child) = cost(parent) + |child - parent|
//                   in float, as the planner recomputes them)
//   kEventBest      after the iteration's rewires, when the best solution node or its cost changed
//   kEventBlocked   the edge nearest -> position was blocked: nothing added
//   kEventDuplicate the sample coincided with its nearest node: nothing added
// Every iteration that runs ends in exactly one of node, blocked or duplicate records.
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"

namespace aerobatch {

enum PlanEventType : int32_t {
  kEventNode = 1,
  kEventRewire = 2,
  kEventBest = 3,
  kEventBlocked = 4,
  kEventDuplicate = 5,
};

// 44 bytes; fields a type does not use are -1 (indices) or 0 (floats).
struct PlanEvent {
  int32_t type;       // PlanEventType
  int32_t iteration;  // 0 for the root, else the 1-based iteration that wrote it
  int32_t node;       // node: the new node; rewire: the rewired node; best: the best node
  int32_t parent;     // node: the chosen parent; rewire: the new parent
  int32_t aux;        // node, blocked, duplicate: the nearest node; rewire: the old parent
  int32_t n_near;     // node: near-set size
  float x, y, z;      // node: its position; blocked: the point not reached; duplicate: the sample
  float cost;         // node: its cost; rewire: the node's new cost; best: the best cost
  float radius;       // node: the near radius (see above)
};

struct PlanEventSink {
  const int32_t* slot = nullptr;  // (n_envs) env's slot or -1; null: no env logs
  PlanEvent* records = nullptr;   // (n_slots x capacity)
  int64_t* produced = nullptr;    // (n_slots) records produced, written or not
  int32_t capacity = 0;

  AB_HD_INLINE int32_t slot_of(int64_t e) const { return slot ? slot[e] : -1; }
  AB_HD_INLINE void push(int32_t s, int64_t* count, const PlanEvent& ev) const {
    if (*count < int64_t(capacity)) records[int64_t(s) * capacity + *count] = ev;
    ++*count;
  }
};

AB_HD_INLINE PlanEvent make_plan_event(int32_t type, int32_t iteration) {
  PlanEvent ev;
  ev.type = type;
  ev.iteration = iteration;
  ev.node = ev.parent = ev.aux = -1;
  ev.n_near = 0;
  ev.x = ev.y = ev.z = ev.cost = ev.radius = 0.0f;
  return ev;
}

}  // namespace aerobatch
