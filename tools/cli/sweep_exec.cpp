#include "tools/cli/sweep_exec.h"

#include <algorithm>
#include <chrono>

#include "envs/families/params.h"
#include "host/parallel_failure.h"
#include "tools/cli/plan_json.h"

namespace aerobatch::cli {

std::vector<PlanProblem> SweepWorlds::problems(const SweepCell& c,
                                               const std::vector<int64_t>& runs) {
  const SweepMap& m = plan_.maps[c.map];
  std::vector<PlanProblem> out;
  if (!m.is_family) {
    if (map_ != c.map || !named_) {
      batch_.reset();
      named_ = std::make_unique<MapWorld>(build_named_map(plan_.backend, m.named));
      map_ = c.map;
    }
    for (int64_t r : runs) out.push_back(problem_for_map(*named_, plan_.seed_of(r)));
    return out;
  }
  uint64_t lo = UINT64_MAX, hi = 0;
  for (int64_t r : runs) {
    lo = std::min(lo, plan_.world_of(r));
    hi = std::max(hi, plan_.world_of(r) + 1);
  }
  if (map_ != c.map || !batch_ || lo < first_ || hi > end_) {
    named_.reset();
    batch_.reset();  // free the old worlds before making the new ones
    batch_ = std::make_unique<WorldBatch>(
        WorldBatch::generate(plan_.backend, plan_.world_spec(m), lo, int64_t(hi - lo)));
    map_ = c.map;
    first_ = lo;
    end_ = hi;
  }
  // problems_for_batch plans env e in world e of the batch with stream index = its world number;
  // only the planner seed differs between the runs of one world
  const std::vector<PlanProblem> per_world = problems_for_batch(*batch_, 0);
  for (int64_t r : runs) {
    PlanProblem p = per_world[size_t(plan_.world_of(r) - first_)];
    p.seed = plan_.seed_of(r);
    out.push_back(p);
  }
  return out;
}

EsdfBatchView SweepWorlds::view() const { return named_ ? named_->view() : batch_->view(); }

namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// The records of `runs` of cell c from results[first ...], each timed at per_plan ms.
CellRuns records_of(const SweepPlan& plan, const SweepCell& c, const std::vector<int64_t>& runs,
                    const std::vector<PlanResult>& results, size_t first, double per_plan) {
  CellRuns out;
  out.lines.resize(runs.size());
  out.records.resize(runs.size());
  const SweepMap& m = plan.maps[c.map];
  const int64_t n = int64_t(runs.size());
  // on all the CPU's threads: a large sweep's records (paths included) are most of its host time
  ParallelFailure failure;  // a record that does not fit in memory
#pragma omp parallel for schedule(static)
  for (int64_t k = 0; k < n; ++k)
    failure.guard(k, [&] {
      const size_t i = size_t(k);
      nlohmann::json j = run_json(m.name, planner_name(c.planner), plan.seed_of(runs[i]),
                                  plan.base.iterations, results[first + i], per_plan);
      j["near"] = plan.near_name();  // the sweep's near set (RRT ignores it)
      if (plan.base.k_nearest) j["k_scale"] = double(plan.base.k_scale);  // what resume checks
      if (m.is_family) {
        j["family"] = family_name(m.family);
        j["world"] = plan.world_of(runs[i]);
        j["world_seed"] = plan.world_seed;
      }
      out.lines[i] = j.dump();
      out.records[i] = {key_of_record(j), record_of(j)};
    });
  failure.rethrow_if_failed();
  return out;
}

}  // namespace

CellRuns plan_cell_runs(const SweepPlan& plan, const SweepCell& c, const std::vector<int64_t>& runs,
                        SweepWorlds& worlds) {
  CellRuns out;
  if (runs.empty()) return out;
  const std::vector<PlanProblem> problems = worlds.problems(c, runs);
  const PlanBatchResult res =
      plan_batch(plan.backend, worlds.view(), problems, params_for(c.planner, plan.base));
  out = records_of(plan, c, runs, res.runs, 0, res.wall_ms / double(runs.size()));
  out.wall_ms = res.wall_ms;
  return out;
}

SweepRunPlanner::SweepRunPlanner(const SweepPlan& plan, std::vector<std::vector<int64_t>> shares)
    : plan_(plan), cells_(plan.cells()), shares_(std::move(shares)), worlds_(plan) {}

std::vector<size_t> SweepRunPlanner::map_group(size_t c, std::vector<PlanProblem>* problems,
                                               std::vector<PlannerKind>* kinds) {
  std::vector<size_t> group;
  for (size_t k = c; k < cells_.size() && cells_[k].map == cells_[c].map; ++k)
    if (!shares_[k].empty()) group.push_back(k);
  for (size_t k : group) {
    const std::vector<PlanProblem> p = worlds_.problems(cells_[k], shares_[k]);
    problems->insert(problems->end(), p.begin(), p.end());
    kinds->insert(kinds->end(), p.size(), cells_[k].planner);
  }
  return group;
}

SweepRunPlanner::MapBatch SweepRunPlanner::plan_map_batch(const SweepPlan& plan,
                                                          const EsdfBatchView& view,
                                                          std::vector<size_t> group,
                                                          const std::vector<PlanProblem>& problems,
                                                          const std::vector<PlannerKind>& kinds) {
  const auto t0 = std::chrono::steady_clock::now();
  MapBatch b;
  b.group = std::move(group);
  b.result = plan_batch(plan.backend, view, problems, plan.base, kinds);
  b.call_ms = ms_since(t0);
  return b;
}

void SweepRunPlanner::prefetch_after(size_t c) {
  if (!plan_.plan_ahead) return;
  size_t n = c;
  while (n < cells_.size() && cells_[n].map == cells_[c].map) ++n;
  while (n < cells_.size() && shares_[n].empty()) ++n;
  if (n == cells_.size() || plan_.maps[cells_[n].map].is_family) return;
  // the problems (and the map's world) here; the planning on the other thread
  std::vector<PlanProblem> problems;
  std::vector<PlannerKind> kinds;
  std::vector<size_t> group = map_group(n, &problems, &kinds);
  const EsdfBatchView view = worlds_.view();
  next_cell_ = n;
  next_ = std::async(
      std::launch::async,
      [this, view, group = std::move(group), problems = std::move(problems),
       kinds = std::move(kinds)]() { return plan_map_batch(plan_, view, group, problems, kinds); });
}

CellRuns SweepRunPlanner::records(MapBatch& batch, size_t c) {
  const auto t0 = std::chrono::steady_clock::now();
  const PlanBatchResult& res = batch.result;
  planning_ms_ += res.wall_ms;
  batch_before_ms_ += res.before_ms;
  batch_after_ms_ += res.after_ms;
  batch_release_ms_ += batch.call_ms - res.before_ms - res.wall_ms - res.after_ms;
  size_t planned = 0;
  for (size_t k : batch.group) planned += shares_[k].size();
  const double per_plan = planned > 0 ? res.wall_ms / double(planned) : 0.0;
  CellRuns mine;
  size_t offset = 0;
  for (size_t k : batch.group) {
    CellRuns r = records_of(plan_, cells_[k], shares_[k], res.runs, offset, per_plan);
    r.wall_ms = per_plan * double(shares_[k].size());
    offset += shares_[k].size();
    if (k == c)
      mine = std::move(r);
    else
      ready_[k] = std::move(r);
  }
  records_ms_ += ms_since(t0);
  return mine;
}

void SweepRunPlanner::collect_ahead() {
  const auto t0 = std::chrono::steady_clock::now();
  MapBatch ahead = next_.get();
  waiting_ms_ += ms_since(t0);
  const size_t first = next_cell_;
  prefetch_after(first);  // the GPU plans the next map while this one's records are made
  ready_[first] = records(ahead, first);
}

CellRuns SweepRunPlanner::cell(size_t c) {
  if (shares_[c].empty()) return CellRuns{};  // nothing of c is this process's to plan
  // planned with an earlier cell of its map: the batch in flight, if any, plans on meanwhile
  auto done = ready_.find(c);
  // otherwise c's batch is in flight, or c is planned below, where no batch may be in flight
  while (done == ready_.end() && next_.valid()) {
    collect_ahead();
    done = ready_.find(c);
  }
  if (done != ready_.end()) {
    CellRuns out = std::move(done->second);
    ready_.erase(done);
    return out;
  }
  const SweepCell& cell = cells_[c];
  if (!plan_.fuse_maps || plan_.maps[cell.map].is_family) {
    CellRuns out = plan_cell_runs(plan_, cell, shares_[c], worlds_);
    planning_ms_ += out.wall_ms;
    return out;
  }
  // this cell and the later cells of its map (cells are map-major), as one batch, planned now
  std::vector<PlanProblem> problems;
  std::vector<PlannerKind> kinds;
  std::vector<size_t> group = map_group(c, &problems, &kinds);
  if (problems.empty()) return CellRuns{};
  MapBatch batch = plan_map_batch(plan_, worlds_.view(), std::move(group), problems, kinds);
  prefetch_after(c);
  return records(batch, c);
}

}  // namespace aerobatch::cli
