#include "planners/plan_events.h"

#include <set>

#include "host/error.h"
#include "host/memory.h"

namespace aerobatch {

int32_t default_event_capacity(const PlannerParams& params) {
  const int64_t c = 4 * (int64_t(params.iterations) + 1) + 64;
  return c < kMaxEventCapacity ? int32_t(c) : kMaxEventCapacity;
}

int32_t event_capacity(const PlanEventRequest& request, const PlannerParams& params) {
  return request.capacity > 0 ? request.capacity : default_event_capacity(params);
}

const char* plan_event_type_name(int32_t type) {
  switch (type) {
    case kEventNode: return "node";
    case kEventRewire: return "rewire";
    case kEventBest: return "best";
    case kEventBlocked: return "blocked";
    case kEventDuplicate: return "duplicate";
    default: return "?";
  }
}

void validate_event_request(const PlanEventRequest& request, int64_t n_problems) {
  if (request.capacity < 0 || request.capacity > kMaxEventCapacity)
    throw InputError("event_capacity", std::to_string(request.capacity),
                     "0 (default) or 1.." + std::to_string(kMaxEventCapacity));
  std::set<int64_t> seen;
  for (int64_t p : request.problems) {
    if (p < 0 || p >= n_problems)
      throw InputError(
          "event_problems", std::to_string(p),
          n_problems > 0 ? "0.." + std::to_string(n_problems - 1) : "none (no problems)");
    if (!seen.insert(p).second)
      throw InputError("event_problems", std::to_string(p), "each problem at most once");
  }
}

uint64_t plan_events_bytes(const PlanEventRequest& request, const PlannerParams& params) {
  const uint64_t slots = uint64_t(request.problems.size());
  if (slots == 0) return 0;
  const std::string what = std::to_string(slots) + " logged plans";
  const uint64_t per_slot =
      uint64_t(event_capacity(request, params)) * sizeof(PlanEvent) + sizeof(int64_t) +
      (uint64_t(params.iterations) + 1) * (sizeof(Vec3) + sizeof(int32_t) + sizeof(float));
  return checked_mul(slots, per_slot, "event_capacity", what);
}

}  // namespace aerobatch
