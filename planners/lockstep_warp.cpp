#include "planners/lockstep_warp.h"

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <new>

#include "planners/plan_team.h"
#include "planners/warp_ops.h"

namespace aerobatch {

namespace {

// the warp whose lane is starting (a fiber's entry takes no arguments): one per host thread
thread_local LockstepWarp* t_starting_warp = nullptr;

}  // namespace

LaneOrder forward_lanes() {
  LaneOrder o{};
  for (int32_t l = 0; l < 32; ++l) o[size_t(l)] = l;
  return o;
}

LaneOrder reverse_lanes() {
  LaneOrder o{};
  for (int32_t l = 0; l < 32; ++l) o[size_t(l)] = 31 - l;
  return o;
}

LaneOrder shuffled_lanes(uint64_t key) {
  LaneOrder o = forward_lanes();
  uint64_t s = key;
  for (int32_t i = 31; i > 0; --i) {  // Fisher-Yates on splitmix64
    s += 0x9E3779B97F4A7C15ull;
    uint64_t z = s;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    std::swap(o[size_t(i)], o[size_t(z % uint64_t(i + 1))]);
  }
  return o;
}

LockstepWarp::LockstepWarp(size_t stack_bytes) {
  const size_t page = size_t(sysconf(_SC_PAGESIZE));
  stack_bytes_ = (stack_bytes + page - 1) / page * page;
  map_bytes_ = stack_bytes_ + page;
  for (void*& s : stacks_) {
    void* m = mmap(nullptr, map_bytes_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED) {
      for (void*& t : stacks_)
        if (t) munmap(t, map_bytes_);
      throw std::bad_alloc();
    }
    // the lowest page faults instead of a stack overflow writing past the stack
    mprotect(m, page, PROT_NONE);
    s = m;
  }
}

LockstepWarp::~LockstepWarp() {
  for (void* s : stacks_)
    if (s) munmap(s, map_bytes_);
}

void LockstepWarp::lane_entry() {
  LockstepWarp* w = t_starting_warp;
  const int32_t lane = w->starting_lane_;
  std::exception_ptr thrown;
  try {
    (*w->body_)(LockstepTeam(w, lane));
  } catch (...) {
    thrown = std::current_exception();
  }
  // outside the handler: leaving one by a context switch would leave the exception in this
  // thread's C++ runtime as still being handled
  if (thrown) {
    w->failure_ = std::move(thrown);
    w->stop();
  }
  w->done_[size_t(lane)] = true;
  w->pass_on(lane, /*finished=*/true);
}

void LockstepWarp::stop() {
  fiber_switch(&abandoned_, &scheduler_);
  std::abort();  // the lanes' contexts are never resumed after a stop
}

void LockstepWarp::pass_on(int32_t lane, bool finished) {
  int32_t pos = position_[size_t(lane)] + 1;
  if (pos == kLanes) {  // the round is complete: every lane has reached this collective or its end
    if (round_diverged() || done_[0]) stop();  // a divergence, or every lane finished
    ++by_op_[size_t(op_[0])];
    pos = 0;
  }
  const int32_t next = order_[size_t(pos)];
  if (!started_[size_t(next)]) {
    started_[size_t(next)] = true;
    starting_lane_ = next;
  }
  // a finished lane's context is not resumed again
  fiber_switch(finished ? &abandoned_ : &lanes_[size_t(lane)], &lanes_[size_t(next)]);
}

const char* LockstepWarp::op_name(Op op) {
  switch (op) {
    case Op::kSync: return "sync";
    case Op::kBallot: return "rank_of";
    case Op::kBallotMask: return "ballot";
    case Op::kReduceMin: return "reduce_min";
    case Op::kBroadcast: return "broadcast";
    case Op::kShfl: return "shfl";
    case Op::kShflFloat: return "shfl(float)";
    case Op::kInclusiveSum: return "inclusive_sum";
    case Op::kPeers: return "peers";
    case Op::kSegment: return "segment_of";
  }
  return "?";
}

bool LockstepWarp::round_diverged() {
  const auto where = [&](int32_t l) {
    return "lane " + std::to_string(l) +
           (done_[size_t(l)] ? std::string(" finished")
                             : std::string(" waits at ") + op_name(op_[size_t(l)])) +
           " after " + std::to_string(passed_[size_t(l)]) + " collectives";
  };
  for (int32_t l = 1; l < kLanes; ++l) {
    const bool same = done_[size_t(l)] == done_[0] && passed_[size_t(l)] == passed_[0] &&
                      (done_[0] || op_[size_t(l)] == op_[0]);
    if (!same) {
      failure_ = std::make_exception_ptr(
          LockstepDivergence("lockstep warp: lanes diverged: " + where(0) + ", " + where(l)));
      return true;
    }
  }
  return false;
}

void LockstepWarp::run(const std::function<void(const LockstepTeam&)>& body,
                       const LaneOrder& order) {
  std::array<bool, kLanes> seen{};
  for (int32_t l : order) {
    if (l < 0 || l >= kLanes || seen[size_t(l)])
      throw std::invalid_argument("lockstep warp: the lane order is not a permutation of 0..31");
    seen[size_t(l)] = true;
  }
  body_ = &body;
  order_ = order;
  for (int32_t p = 0; p < kLanes; ++p) position_[size_t(order[size_t(p)])] = p;
  failure_ = nullptr;
  by_op_.fill(0);
  passed_.fill(0);
  done_.fill(false);
  started_.fill(false);
  const size_t guard = map_bytes_ - stack_bytes_;
  for (int32_t l = 0; l < kLanes; ++l)
    fiber_make(&lanes_[size_t(l)], static_cast<char*>(stacks_[size_t(l)]) + guard, stack_bytes_,
               &LockstepWarp::lane_entry);
  // the lanes pass control to each other in order (two context switches a collective and lane
  // through a scheduler took twice as long); the last one to finish, or a failure, comes back
  t_starting_warp = this;
  started_[size_t(order[0])] = true;
  starting_lane_ = order[0];
  fiber_switch(&scheduler_, &lanes_[size_t(order[0])]);
  body_ = nullptr;
  if (failure_) std::rethrow_exception(failure_);
}

const LockstepWarp::Slot* LockstepWarp::exchange(int32_t lane, Op op, Slot mine) {
  const int64_t k = passed_[size_t(lane)];
  Slot* round = slots_[k & 1];
  round[lane] = mine;
  op_[size_t(lane)] = op;
  pass_on(lane, /*finished=*/false);
  passed_[size_t(lane)] = k + 1;
  return round;
}

void LockstepTeam::sync() const { warp_->exchange(lane_, LockstepWarp::Op::kSync, {}); }

void LockstepTeam::min_pair(float* v, int32_t* i) const { warp_min_pair(*this, v, i); }

int32_t LockstepTeam::rank_of(bool pred, int32_t* count) const {
  const LockstepWarp::Slot* s =
      warp_->exchange(lane_, LockstepWarp::Op::kBallot, {0.0f, pred ? 1 : 0, 0});
  int32_t below = 0, all = 0;
  for (int32_t l = 0; l < 32; ++l) {
    all += s[l].a;
    if (l < lane_) below += s[l].a;
  }
  *count = all;
  return below;
}

uint32_t LockstepTeam::ballot(bool pred) const {
  const LockstepWarp::Slot* s =
      warp_->exchange(lane_, LockstepWarp::Op::kBallotMask, {0.0f, pred ? 1 : 0, 0});
  uint32_t mask = 0;
  for (int32_t l = 0; l < 32; ++l) mask |= uint32_t(s[l].a) << l;
  return mask;
}

uint32_t LockstepTeam::reduce_min(uint32_t v) const {
  const LockstepWarp::Slot* s =
      warp_->exchange(lane_, LockstepWarp::Op::kReduceMin, {0.0f, 0, int64_t(v)});
  uint32_t m = uint32_t(s[0].b);
  for (int32_t l = 1; l < 32; ++l)
    if (uint32_t(s[l].b) < m) m = uint32_t(s[l].b);
  return m;
}

float LockstepTeam::broadcast(float v) const {
  return warp_->exchange(lane_, LockstepWarp::Op::kBroadcast, {v, 0, 0})[0].f;
}

int32_t LockstepTeam::shfl(int32_t v, int32_t src) const {
  // __shfl_sync reads lane src modulo the warp's width
  return warp_->exchange(lane_, LockstepWarp::Op::kShfl, {0.0f, v, 0})[src & 31].a;
}

float LockstepTeam::shfl(float v, int32_t src) const {
  return warp_->exchange(lane_, LockstepWarp::Op::kShflFloat, {v, 0, 0})[src & 31].f;
}

int32_t LockstepTeam::inclusive_sum(int32_t v) const {
  const LockstepWarp::Slot* s =
      warp_->exchange(lane_, LockstepWarp::Op::kInclusiveSum, {0.0f, v, 0});
  uint32_t sum = 0;  // wraps as the shuffles' int adds do
  for (int32_t l = 0; l <= lane_; ++l) sum += uint32_t(s[l].a);
  return int32_t(sum);
}

void LockstepTeam::peers(int32_t key, int32_t* rank, int32_t* count, int32_t* leader) const {
  const LockstepWarp::Slot* s = warp_->exchange(lane_, LockstepWarp::Op::kPeers, {0.0f, key, 0});
  *rank = 0;
  *count = 0;
  *leader = -1;
  for (int32_t l = 0; l < 32; ++l) {
    if (s[l].a != key) continue;
    if (*leader < 0) *leader = l;
    if (l < lane_) ++*rank;
    ++*count;
  }
}

int32_t LockstepTeam::segment_of(int32_t t, int32_t incl) const {
  const LockstepWarp::Slot* s = warp_->exchange(lane_, LockstepWarp::Op::kSegment, {0.0f, incl, 0});
  int32_t n = 0;
  for (int32_t l = 0; l < 32; ++l) {
    if (l > 0 && s[l].a < s[l - 1].a)
      throw LockstepDivergence("lockstep warp: segment_of: incl decreases from lane " +
                               std::to_string(l - 1) + " (" + std::to_string(s[l - 1].a) +
                               ") to lane " + std::to_string(l) + " (" + std::to_string(s[l].a) +
                               ")");
    n += s[l].a <= t;
  }
  return n < 31 ? n : 31;
}

bool LockstepTeam::sort_pairs(int32_t* idx, float* dist, int64_t base, int64_t ns, int32_t m,
                              int32_t key_bound) const {
  // the contract WarpTeam's sort relies on without checking: distinct ids in [0, key_bound)
  if (m <= 64 && leader()) {
    for (int32_t a = 0; a < m; ++a) {
      const int32_t k = idx[base + a * ns];
      if (k < 0 || k >= key_bound)
        throw LockstepDivergence("lockstep warp: sort_pairs: id " + std::to_string(k) +
                                 " outside [0, " + std::to_string(key_bound) + ")");
      for (int32_t b = 0; b < a; ++b)
        if (idx[base + b * ns] == k)
          throw LockstepDivergence("lockstep warp: sort_pairs: id " + std::to_string(k) + " twice");
    }
  }
  return warp_sort_pairs(*this, idx, dist, base, ns, m, key_bound);
}

}  // namespace aerobatch
