// A warp emulated on the CPU: 32 lanes run one team body (planners/plan_team.h's interface) in
// lockstep, so that the warp kernel's code (planners/rrt_warp.cu runs it with WarpTeam) can be
// checked against the one-thread team without a GPU.
//
// Each lane is a fiber (planners/fiber.h) with a stack of its own; every collective (sync,
// min_pair, shfl, ...) is where a lane yields. Between two collectives the lanes run one after
// another in a chosen order, and only then does any lane get the collective's result. That makes
// two kinds of warp bug visible on the CPU:
// - a missing sync: a lane that reads what another lane writes between the same two collectives
//   sees the write in one order and not in another, so results that depend on the order are
//   such a read (run the same body in two orders and compare);
// - divergence: lanes that reach different collectives, or finish while others wait at one (a
//   hang or undefined behaviour on a GPU), throw LockstepDivergence naming the lanes, the
//   collectives and how many each had passed.
// The primitives' results are WarpTeam's, defined here from their specification (plan_team.h),
// not from its instructions: ballots, minima, prefix sums and peers over the lanes in lane order.
// min_pair and sort_pairs run WarpTeam's own code on them (planners/warp_ops.h).
//
// What it cannot show: every collective here orders memory as __syncwarp does, while CUDA's
// shuffles, ballots and matches formally do not; so a read and another lane's write that only a
// shuffle separates pass. (Of the planner's explicit syncs, five removed one at a time changed no
// result here: each write they guard is behind some other collective as well.) It checks the team
// code's logic and control flow; WarpTeam's own shuffles, nvcc's code and the GPU are still the
// GPU tests' to check.
#pragma once

#include <array>
#include <cstdint>
#include <exception>
#include <functional>
#include <stdexcept>
#include <string>

#include "planners/fiber.h"

namespace aerobatch {

class LockstepWarp;

struct LockstepDivergence : std::logic_error {
  using std::logic_error::logic_error;
};

// What lane l of a LockstepWarp calls: WarpTeam's operations, with WarpTeam's results.
class LockstepTeam {
 public:
  int32_t lane() const { return lane_; }
  int32_t size() const { return 32; }
  bool leader() const { return lane_ == 0; }
  void sync() const;
  void min_pair(float* v, int32_t* i) const;
  int32_t rank_of(bool pred, int32_t* count) const;
  uint32_t ballot(bool pred) const;
  uint32_t reduce_min(uint32_t v) const;
  float broadcast(float v) const;
  int32_t shfl(int32_t v, int32_t src) const;
  float shfl(float v, int32_t src) const;
  int32_t inclusive_sum(int32_t v) const;
  void peers(int32_t key, int32_t* rank, int32_t* count, int32_t* leader) const;
  // throws LockstepDivergence where incl is not non-decreasing over the lanes (WarpTeam's
  // binary search assumes it)
  int32_t segment_of(int32_t t, int32_t incl) const;
  // min_pair and sort_pairs are WarpTeam's own code (planners/warp_ops.h) on the primitives here
  bool sort_pairs(int32_t* idx, float* dist, int64_t base, int64_t ns, int32_t m,
                  int32_t key_bound) const;

 private:
  friend class LockstepWarp;
  LockstepTeam(LockstepWarp* warp, int32_t lane) : warp_(warp), lane_(lane) {}
  LockstepWarp* warp_;
  int32_t lane_;
};

// The lanes' order between collectives: a permutation of 0..31.
using LaneOrder = std::array<int32_t, 32>;
LaneOrder forward_lanes();
LaneOrder reverse_lanes();
// a permutation drawn from `key` (a fixed function of it)
LaneOrder shuffled_lanes(uint64_t key);

class LockstepWarp {
 public:
  static constexpr int32_t kLanes = 32;
  // stack_bytes per lane, below a guard page
  explicit LockstepWarp(size_t stack_bytes = size_t(1) << 18);
  ~LockstepWarp();
  LockstepWarp(const LockstepWarp&) = delete;
  LockstepWarp& operator=(const LockstepWarp&) = delete;

  // Runs body(team) on every lane to its end. Throws LockstepDivergence (above), or what the
  // body threw on a lane, after which no lane runs on: the other lanes' frames are abandoned,
  // not unwound, so a body holds nothing across a collective that needs destroying (a planner
  // body holds only numbers).
  void run(const std::function<void(const LockstepTeam&)>& body, const LaneOrder& order);

  // the collectives every lane has passed in the last run, in all and by operation
  int64_t collectives() const {
    int64_t all = 0;
    for (int64_t c : by_op_) all += c;
    return all;
  }
  enum class Op : int32_t {
    kSync,
    kBallot,
    kBallotMask,
    kReduceMin,
    kBroadcast,
    kShfl,
    kShflFloat,
    kInclusiveSum,
    kPeers,
    kSegment,
  };
  static constexpr int32_t kOps = int32_t(Op::kSegment) + 1;
  const std::array<int64_t, kOps>& collectives_by_op() const { return by_op_; }
  static const char* op_name(Op op);

 private:
  friend class LockstepTeam;
  struct Slot {
    float f = 0.0f;
    int32_t a = 0;
    int64_t b = 0;
  };
  // Posts lane's slot for collective op and yields until every lane has posted; returns the 32
  // slots of this collective (valid until the lane's next collective).
  const Slot* exchange(int32_t lane, Op op, Slot mine);
  static void lane_entry();
  // hands control to the next lane in order (at a round's end, after checking it): `finished`,
  // from a lane that has run its body to the end
  void pass_on(int32_t lane, bool finished);
  // returns to run(), which throws failure_ if set; no lane runs on. (It switches away from
  // frames that are never unwound: whatever a caller must destroy is destroyed before.)
  [[noreturn]] void stop();
  // false where every lane waits at the same collective, or every lane has finished; else sets
  // failure_ to the LockstepDivergence that says how they differ
  bool round_diverged();

  size_t stack_bytes_;
  size_t map_bytes_;
  std::array<void*, kLanes> stacks_{};
  FiberContext scheduler_;  // run()'s, while the lanes run
  std::array<FiberContext, kLanes> lanes_{};
  FiberContext abandoned_;  // where a lane that is never resumed saves itself when it leaves
  // double-buffered by the collective's parity: a lane that resumes early and posts to the next
  // collective never overwrites a slot another lane has still to read
  Slot slots_[2][kLanes];
  std::array<Op, kLanes> op_{};
  std::array<int64_t, kLanes> passed_{};  // collectives passed, per lane
  std::array<bool, kLanes> done_{};
  std::array<bool, kLanes> started_{};
  LaneOrder order_{};
  std::array<int32_t, kLanes> position_{};  // each lane's place in order_
  std::exception_ptr failure_;
  const std::function<void(const LockstepTeam&)>* body_ = nullptr;
  int32_t starting_lane_ = -1;
  std::array<int64_t, kOps> by_op_{};
};

}  // namespace aerobatch
