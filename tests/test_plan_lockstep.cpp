// The warp kernel's body on the CPU (PlanKernel::kLockstep, planners/lockstep_warp.h): first the
// emulated warp itself (its collectives against their definitions, computed here lane by lane;
// a missing sync and divergent lanes caught), then every planner's warp code against the
// one-thread kernel, run by run and event by event.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "envs/maps/named_maps.h"
#include "host/error.h"
#include "planners/lockstep_warp.h"
#include "planners/rrt.h"
#include "tests/support/plan_compare.h"

namespace aerobatch {
namespace {

constexpr int kLanes = 32;

// a lane's input in round r: a small integer, so that ties and repeats occur
int32_t input(int32_t lane, int32_t r, uint32_t salt) {
  uint32_t h = uint32_t(lane) * 0x9E3779B1u ^ uint32_t(r) * 0x85EBCA77u ^ salt;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  h ^= h >> 12;
  return int32_t(h % 7u);
}

struct LaneOutputs {
  std::vector<float> min_v;
  std::vector<int32_t> min_i, rank, count, shfl_v, sum, peer_rank, peer_count, peer_leader, segment;
  std::vector<uint32_t> ballot, reduce_min;
  std::vector<float> bcast_f;
};

TEST(LockstepWarp, CollectivesGiveTheirDefinitionsOnEveryLaneInEveryOrder) {
  constexpr int32_t kRounds = 40;
  for (const LaneOrder& order : {forward_lanes(), reverse_lanes(), shuffled_lanes(7)}) {
    std::vector<LaneOutputs> out(kLanes);
    LockstepWarp warp;
    warp.run(
        [&](const LockstepTeam& team) {
          LaneOutputs& o = out[size_t(team.lane())];
          const int32_t l = team.lane();
          for (int32_t r = 0; r < kRounds; ++r) {
            float v = float(input(l, r, 1));
            int32_t i = input(l, r, 2) + 10 * l;
            team.min_pair(&v, &i);
            o.min_v.push_back(v);
            o.min_i.push_back(i);
            int32_t c = 0;
            o.rank.push_back(team.rank_of(input(l, r, 3) > 3, &c));
            o.count.push_back(c);
            o.ballot.push_back(team.ballot(input(l, r, 12) > 2));
            o.reduce_min.push_back(team.reduce_min(uint32_t(input(l, r, 13)) * 0x30000001u));
            o.bcast_f.push_back(team.broadcast(float(input(l, r, 5)) + 0.5f));
            o.shfl_v.push_back(team.shfl(input(l, r, 6), input(l, r, 7) * 5 + 3));
            o.sum.push_back(team.inclusive_sum(input(l, r, 8)));
            int32_t pr = 0, pc = 0, pl = 0;
            team.peers(input(l, r, 9), &pr, &pc, &pl);
            o.peer_rank.push_back(pr);
            o.peer_count.push_back(pc);
            o.peer_leader.push_back(pl);
            // incl: a non-decreasing prefix sum over lanes, as the planner passes it
            int32_t incl = 0;
            for (int32_t k = 0; k <= l; ++k) incl += input(k, r, 10) % 3;
            o.segment.push_back(team.segment_of(input(l, r, 11) * 4, incl));
          }
        },
        order);
    // min_pair is two reduce_mins, a ballot and a shuffle (planners/warp_ops.h): 12 a round
    EXPECT_EQ(warp.collectives(), kRounds * 12);
    for (int32_t r = 0; r < kRounds; ++r)
      for (int32_t l = 0; l < kLanes; ++l) {
        SCOPED_TRACE("round " + std::to_string(r) + " lane " + std::to_string(l));
        const LaneOutputs& o = out[size_t(l)];
        float bv = 1e30f;
        int32_t bi = 1 << 30;
        int32_t rank = 0, count = 0, sum = 0, pr = 0, pc = 0, pl = -1, seg = 0;
        uint32_t ballot = 0, red_min = 0xFFFFFFFFu;
        for (int32_t k = 0; k < kLanes; ++k) {
          const float v = float(input(k, r, 1));
          const int32_t i = input(k, r, 2) + 10 * k;
          if (v < bv || (v == bv && i < bi)) {
            bv = v;
            bi = i;
          }
          if (input(k, r, 12) > 2) ballot |= 1u << k;
          const uint32_t rv = uint32_t(input(k, r, 13)) * 0x30000001u;
          if (rv < red_min) red_min = rv;
          const bool p = input(k, r, 3) > 3;
          count += p;
          rank += p && k < l;
          if (k <= l) sum += input(k, r, 8);
          if (input(k, r, 9) == input(l, r, 9)) {
            if (pl < 0) pl = k;
            pr += k < l;
            ++pc;
          }
          int32_t incl = 0;
          for (int32_t j = 0; j <= k; ++j) incl += input(j, r, 10) % 3;
          seg += incl <= input(l, r, 11) * 4;
        }
        EXPECT_EQ(o.min_v[size_t(r)], bv);
        EXPECT_EQ(o.min_i[size_t(r)], bi);
        EXPECT_EQ(o.rank[size_t(r)], rank);
        EXPECT_EQ(o.ballot[size_t(r)], ballot);
        EXPECT_EQ(o.reduce_min[size_t(r)], red_min);
        EXPECT_EQ(o.count[size_t(r)], count);
        EXPECT_EQ(o.bcast_f[size_t(r)], float(input(0, r, 5)) + 0.5f);
        EXPECT_EQ(o.shfl_v[size_t(r)], input((input(l, r, 7) * 5 + 3) % 32, r, 6));
        EXPECT_EQ(o.sum[size_t(r)], sum);
        EXPECT_EQ(o.peer_rank[size_t(r)], pr);
        EXPECT_EQ(o.peer_count[size_t(r)], pc);
        EXPECT_EQ(o.peer_leader[size_t(r)], pl);
        EXPECT_EQ(o.segment[size_t(r)], seg < 31 ? seg : 31);
      }
  }
}

// The min pair of values the planner's scans hold: ties in value broken by index, -0 equal to
// +0, negative indices (no best yet), the no-cost sentinel, repeated pairs; against a scan.
TEST(LockstepWarp, MinPairOrdersByValueThenIndexOverEdgeValues) {
  // value sets, one a round in turn, so that each kind of minimum occurs
  const std::vector<std::vector<float>> pools = {
      {0.0f, -0.0f, 1.0f, 3.0e38f},
      {-0.0f, 0.0f},
      {-1.0f, -3.0e38f, 2.5f, -1.0f},
      {1.0e-40f, 0.0f, -0.0f, 7.0f},
      {0.0f, -0.0f, 1.0f, -1.0f, 2.5f, 3.0e38f, -3.0e38f, 1.0e-40f, 7.0f}};
  const int32_t ids[] = {-1, 0, 1, 5, INT32_MAX, INT32_MIN, 40};
  for (int32_t r = 0; r < 400; ++r) {
    std::vector<float> v(kLanes), got_v(kLanes);
    std::vector<int32_t> i(kLanes), got_i(kLanes);
    for (int32_t l = 0; l < kLanes; ++l) {
      const std::vector<float>& pool = pools[size_t(r) % pools.size()];
      v[size_t(l)] = pool[size_t(input(l, r, 21) + input(l, r, 22)) % pool.size()];
      i[size_t(l)] = ids[size_t(input(l, r, 23))];
    }
    LockstepWarp warp;
    warp.run(
        [&](const LockstepTeam& team) {
          float a = v[size_t(team.lane())];
          int32_t b = i[size_t(team.lane())];
          team.min_pair(&a, &b);
          got_v[size_t(team.lane())] = a;
          got_i[size_t(team.lane())] = b;
        },
        r % 2 ? reverse_lanes() : shuffled_lanes(uint64_t(r)));
    float bv = v[0];
    int32_t bi = i[0];
    for (int32_t l = 1; l < kLanes; ++l)
      if (pair_less(v[size_t(l)], i[size_t(l)], bv, bi)) {
        bv = v[size_t(l)];
        bi = i[size_t(l)];
      }
    for (int32_t l = 0; l < kLanes; ++l) {
      SCOPED_TRACE("round " + std::to_string(r) + " lane " + std::to_string(l));
      EXPECT_EQ(got_i[size_t(l)], bi);
      // bit for bit the value of the first lane holding the pair (-0 and +0 differ here)
      EXPECT_EQ(std::signbit(got_v[size_t(l)]), std::signbit(bv));
      EXPECT_EQ(got_v[size_t(l)], bv);
    }
  }
}

TEST(LockstepWarp, SortPairsSortsBySlotIdAndRefusesMoreThan64) {
  for (const int32_t m : {0, 1, 2, 3, 17, 31, 32, 33, 50, 63, 64, 65}) {
    const int64_t ns = 3, base = 1;  // strided slots, as the near buffers are
    std::vector<int32_t> idx(size_t(base + 70 * ns), -7);
    std::vector<float> dist(idx.size(), -7.0f);
    for (int32_t k = 0; k < m; ++k) {
      idx[size_t(base + k * ns)] = (k * 37 + 11) % 101;  // distinct, 0 and 100 among them
      dist[size_t(base + k * ns)] = float(k);
    }
    const std::vector<int32_t> idx0 = idx;
    const std::vector<float> dist0 = dist;
    std::vector<int32_t> ok(kLanes, -1);
    LockstepWarp warp;
    warp.run(
        [&](const LockstepTeam& team) {
          ok[size_t(team.lane())] = team.sort_pairs(idx.data(), dist.data(), base, ns, m, 101);
        },
        reverse_lanes());
    for (int32_t l = 0; l < kLanes; ++l) EXPECT_EQ(ok[size_t(l)], m <= 64 ? 1 : 0) << "m " << m;
    if (m > 64) {
      EXPECT_EQ(idx, idx0);
      continue;
    }
    for (int32_t k = 0; k < m; ++k) {
      const int32_t id = idx[size_t(base + k * ns)];
      if (k > 0) {
        EXPECT_LT(idx[size_t(base + (k - 1) * ns)], id);
      }
      // the distance travelled with its id
      int32_t from = -1;
      for (int32_t j = 0; j < m; ++j)
        if (idx0[size_t(base + j * ns)] == id) from = j;
      ASSERT_GE(from, 0);
      EXPECT_EQ(dist[size_t(base + k * ns)], dist0[size_t(base + from * ns)]);
    }
    for (size_t s = 0; s < idx.size(); ++s) {  // nothing outside the m slots
      const bool slot = s >= size_t(base) && (s - size_t(base)) % size_t(ns) == 0 &&
                        (s - size_t(base)) / size_t(ns) < size_t(m);
      if (!slot) {
        EXPECT_EQ(idx[s], idx0[s]) << "slot " << s;
      }
    }
  }
}

// The radix-rank sort against std::sort: random distinct ids over bounds from 2 to 2^31 - 1 (so
// from 1 to 31 bits), every m up to 64, in shuffled lane orders; and its contract refused.
TEST(LockstepWarp, SortPairsEqualsStdSortOverIdBounds) {
  std::mt19937_64 rng(5);
  int32_t cases = 0;
  for (const int32_t bound : {2, 3, 64, 65, 4001, 1 << 20, INT32_MAX})
    for (int32_t m = 2; m <= 64; ++m) {
      if (m > bound) break;
      std::vector<int32_t> ids;
      std::uniform_int_distribution<int32_t> pick(0, bound - 1);
      while (int32_t(ids.size()) < m) {
        const int32_t k = ids.empty() && m % 3 == 0 ? bound - 1 : pick(rng);  // the top id too
        if (std::find(ids.begin(), ids.end(), k) == ids.end()) ids.push_back(k);
      }
      std::vector<int32_t> idx(ids);
      std::vector<float> dist(static_cast<size_t>(m));
      for (int32_t k = 0; k < m; ++k) dist[size_t(k)] = float(ids[size_t(k)]) * 0.5f + 1.0f;
      LockstepWarp warp;
      warp.run(
          [&](const LockstepTeam& team) {
            EXPECT_TRUE(team.sort_pairs(idx.data(), dist.data(), 0, 1, m, bound));
          },
          shuffled_lanes(uint64_t(m) * 131u + uint64_t(bound)));
      std::sort(ids.begin(), ids.end());
      ASSERT_EQ(idx, ids) << "bound " << bound << " m " << m;
      for (int32_t k = 0; k < m; ++k)
        EXPECT_EQ(dist[size_t(k)], float(ids[size_t(k)]) * 0.5f + 1.0f);
      ++cases;
    }
  EXPECT_GT(cases, 300);
  const auto message = [](std::vector<int32_t> idx, int32_t bound) {
    std::vector<float> dist(idx.size(), 0.0f);
    LockstepWarp warp;
    try {
      warp.run(
          [&](const LockstepTeam& team) {
            team.sort_pairs(idx.data(), dist.data(), 0, 1, int32_t(idx.size()), bound);
          },
          forward_lanes());
    } catch (const LockstepDivergence& e) {
      return std::string(e.what());
    }
    return std::string("no throw");
  };
  EXPECT_EQ(message({3, 9, 4}, 9), "lockstep warp: sort_pairs: id 9 outside [0, 9)");
  EXPECT_EQ(message({3, -1}, 9), "lockstep warp: sort_pairs: id -1 outside [0, 9)");
  EXPECT_EQ(message({3, 5, 3}, 9), "lockstep warp: sort_pairs: id 3 twice");
}

// The leader writes a word the other lanes then read: with a sync between, every order gives
// every lane the written value; without one, the result depends on the order, which is how
// kLockstep shows such a read in the planner.
TEST(LockstepWarp, AReadThatMissesASyncDependsOnTheLaneOrder) {
  for (const bool with_sync : {true, false}) {
    std::vector<std::vector<int32_t>> seen;
    for (const LaneOrder& order : {forward_lanes(), reverse_lanes(), shuffled_lanes(3)}) {
      int32_t word = 0;
      std::vector<int32_t> read(kLanes, -1);
      LockstepWarp warp;
      warp.run(
          [&](const LockstepTeam& team) {
            team.sync();
            if (team.leader()) word = 42;
            if (with_sync) team.sync();
            read[size_t(team.lane())] = word;
            team.sync();
          },
          order);
      seen.push_back(read);
    }
    if (with_sync) {
      for (const std::vector<int32_t>& r : seen) EXPECT_EQ(r, std::vector<int32_t>(kLanes, 42));
    } else {
      EXPECT_NE(seen[0], seen[1]);
      EXPECT_EQ(seen[0], std::vector<int32_t>(kLanes, 42));  // the leader ran first
    }
  }
}

TEST(LockstepWarp, DivergentLanesThrowNamingTheLanesAndCollectives) {
  LockstepWarp warp;
  const auto message = [&](const std::function<void(const LockstepTeam&)>& body) {
    try {
      warp.run(body, forward_lanes());
    } catch (const LockstepDivergence& e) {
      return std::string(e.what());
    }
    return std::string("no throw");
  };
  // lane 3 passes one more sync than the others
  EXPECT_EQ(message([](const LockstepTeam& t) {
              t.sync();
              if (t.lane() == 3) t.sync();
            }),
            "lockstep warp: lanes diverged: lane 0 finished after 1 collectives, lane 3 waits at "
            "sync after 1 collectives");
  // different collectives at the same point
  EXPECT_EQ(message([](const LockstepTeam& t) {
              if (t.lane() == 0) {
                float v = 0.0f;
                int32_t i = 0;
                t.min_pair(&v, &i);
              } else {
                t.sync();
              }
            }),
            "lockstep warp: lanes diverged: lane 0 waits at reduce_min after 0 collectives, lane 1 "
            "waits at sync after 0 collectives");
  // segment_of's precondition: incl non-decreasing over the lanes
  EXPECT_EQ(message([](const LockstepTeam& t) { t.segment_of(0, t.lane() == 5 ? -1 : 0); }),
            "lockstep warp: segment_of: incl decreases from lane 4 (0) to lane 5 (-1)");
  // the warp runs on after a divergence, and a body's own exception comes through
  EXPECT_THROW(warp.run(
                   [](const LockstepTeam& t) {
                     t.sync();
                     if (t.lane() == 9) throw std::runtime_error("lane 9");
                   },
                   shuffled_lanes(1)),
               std::runtime_error);
  int32_t ran = 0;
  warp.run([&](const LockstepTeam& t) { ran += t.leader(); }, forward_lanes());
  EXPECT_EQ(ran, 1);
  LaneOrder bad = forward_lanes();
  bad[5] = 4;
  EXPECT_THROW(warp.run([](const LockstepTeam&) {}, bad), std::invalid_argument);
}

// The warp kernel's body against the one-thread kernel on every map: every planner, the k(n)
// nearest, no node grid, the cell memo, a root in the goal region, at the sweep's 4000 iterations
// (the grid indexes the tree, RRT*'s near sets fill more than one chunk); plans e = 0, 1, 2 mod 3
// run their lanes forward, in reverse and shuffled. Every event too: the leader writes them.
TEST(PlanLockstep, WarpBodyEqualsTheOneThreadKernelEventByEvent) {
  struct Variant {
    PlannerKind kind;
    bool k_nearest, node_grid, memo;
    float tolerance_m;
  };
  const Variant variants[] = {{PlannerKind::kRrt, false, true, false, 1.0f},
                              {PlannerKind::kRrtStar, false, true, false, 1.0f},
                              {PlannerKind::kInformed, false, true, true, 1.0f},
                              {PlannerKind::kRrtStar, true, true, false, 1.0f},
                              {PlannerKind::kRrtStar, false, false, false, 1.0f},
                              {PlannerKind::kInformed, false, true, false, 100.0f}};
  for (NamedMap m : all_named_maps()) {
    const MapWorld w = build_named_map(Backend::kCpu, m);
    std::vector<PlanProblem> problems;
    for (int s = 0; s < 3; ++s) problems.push_back(problem_for_map(w, 7100 + s));
    PlanEventRequest req;
    for (size_t i = 0; i < problems.size(); ++i) req.problems.push_back(int64_t(i));
    for (const Variant& v : variants) {
      PlannerParams p = params_for(v.kind);  // 4000 iterations
      p.k_nearest = v.k_nearest;
      p.node_grid = v.node_grid;
      p.cell_memo = v.memo;
      p.goal_tolerance_m = v.tolerance_m;
      req.capacity = 4 * (p.iterations + 1) + 64;
      std::vector<PlanEventLog> ref_logs, got_logs;
      const PlanBatchResult ref =
          plan_batch(Backend::kCpu, w.view(), problems, p, req, &ref_logs, PlanKernel::kThread);
      const PlanBatchResult got =
          plan_batch(Backend::kCpu, w.view(), problems, p, req, &got_logs, PlanKernel::kLockstep);
      for (size_t e = 0; e < problems.size(); ++e) {
        SCOPED_TRACE(std::string(named_map_name(m)) + " " + planner_name(v.kind) +
                     (v.k_nearest ? " k-nearest" : "") + (v.node_grid ? "" : " no grid") +
                     (v.memo ? " memo" : "") + " tolerance " + std::to_string(v.tolerance_m) +
                     " plan " + std::to_string(e));
        testing::expect_same_run(got.runs[e], ref.runs[e]);
        ASSERT_EQ(got_logs[e].produced, ref_logs[e].produced);
        ASSERT_EQ(got_logs[e].events.size(), ref_logs[e].events.size());
        for (size_t k = 0; k < ref_logs[e].events.size(); ++k)
          ASSERT_EQ(std::memcmp(&got_logs[e].events[k], &ref_logs[e].events[k], sizeof(PlanEvent)),
                    0)
              << "event " << k;
      }
    }
  }
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kEmpty);
  EXPECT_THROW(plan_batch(Backend::kCuda, w.view(), {problem_for_map(w, 1)}, PlannerParams(),
                          PlanKernel::kLockstep),
               std::invalid_argument);
}

// The sweep's launch: a map's three planners mixed in one batch (a planner kind per plan), at
// the sweep's 4000 iterations, on the warp body as on the one-thread kernel, on every map.
TEST(PlanLockstep, MixedPlannersAtTheSweepsIterationsEqualTheOneThreadKernel) {
  for (NamedMap m : all_named_maps()) {
    const MapWorld w = build_named_map(Backend::kCpu, m);
    std::vector<PlanProblem> problems;
    std::vector<PlannerKind> kinds;
    const PlannerKind planners[] = {PlannerKind::kRrt, PlannerKind::kRrtStar,
                                    PlannerKind::kInformed};
    for (int s = 0; s < 4; ++s)
      for (int k = 0; k < 3; ++k) {  // rotated, so that each planner runs in all three lane orders
        problems.push_back(problem_for_map(w, uint64_t(300 + s)));
        kinds.push_back(planners[(s + k) % 3]);
      }
    const PlannerParams p = params_for(PlannerKind::kRrtStar);  // 4000 iterations
    const PlanBatchResult ref =
        plan_batch(Backend::kCpu, w.view(), problems, p, kinds, PlanKernel::kThread);
    const PlanBatchResult got =
        plan_batch(Backend::kCpu, w.view(), problems, p, kinds, PlanKernel::kLockstep);
    for (size_t e = 0; e < problems.size(); ++e) {
      SCOPED_TRACE(std::string(named_map_name(m)) + " " + planner_name(kinds[e]) + " plan " +
                   std::to_string(e));
      testing::expect_same_run(got.runs[e], ref.runs[e]);
    }
  }
}

// AEROBATCH_NEAR_CHECKS=serial (RRT*'s near-set edges one at a time, the form NearChecks is
// timed against) on the warp body: the same runs; and a value the kernels do not know refused by
// name, as the CUDA kernel refuses it.
TEST(PlanLockstep, SerialNearChecksChangeNoRunAndOtherFormsAreRefused) {
  const MapWorld w = build_named_map(Backend::kCpu, NamedMap::kForestDense);
  std::vector<PlanProblem> problems;
  for (int s = 0; s < 3; ++s) problems.push_back(problem_for_map(w, uint64_t(40 + s)));
  PlannerParams p = params_for(PlannerKind::kRrtStar);
  p.iterations = 800;
  const PlanBatchResult ref = plan_batch(Backend::kCpu, w.view(), problems, p, PlanKernel::kThread);
  ASSERT_EQ(setenv("AEROBATCH_NEAR_CHECKS", "serial", 1), 0);
  const PlanBatchResult got =
      plan_batch(Backend::kCpu, w.view(), problems, p, PlanKernel::kLockstep);
  for (size_t e = 0; e < problems.size(); ++e) {
    SCOPED_TRACE("plan " + std::to_string(e));
    testing::expect_same_run(got.runs[e], ref.runs[e]);
  }
  ASSERT_EQ(setenv("AEROBATCH_NEAR_CHECKS", "parallel", 1), 0);
  try {
    plan_batch(Backend::kCpu, w.view(), problems, p, PlanKernel::kLockstep);
    ADD_FAILURE() << "no throw";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("AEROBATCH_NEAR_CHECKS"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("chunked or serial"), std::string::npos) << e.what();
  }
  unsetenv("AEROBATCH_NEAR_CHECKS");
}

}  // namespace
}  // namespace aerobatch
