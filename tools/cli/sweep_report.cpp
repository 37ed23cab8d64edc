#include "tools/cli/sweep_report.h"

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "host/parallel_failure.h"
#include "planners/stats.h"

namespace aerobatch::cli {

namespace {

// What the reports need of one cell's records: the costs of its solved runs in run order (the
// order the means sum them in) and by (world, seed) (the order the pairs are formed in), and its
// runs' times, nodes and edge checks.
struct CellScan {
  int64_t runs = 0;
  std::vector<double> costs, ms, nodes, checks;
  std::vector<std::pair<std::pair<uint64_t, uint64_t>, double>> solved;
};

CellScan scan_cell(const SweepPlan& plan, const SweepCell& c, const RunRecords& records) {
  CellScan out;
  for (int64_t r = 0; r < c.runs; ++r) {
    auto it = records.find(plan.key_of(c, r));
    if (it == records.end()) continue;
    ++out.runs;
    out.ms.push_back(it->second.plan_ms);
    out.nodes.push_back(double(it->second.nodes));
    out.checks.push_back(double(it->second.edge_checks));
    if (it->second.success) {
      out.costs.push_back(it->second.cost);
      out.solved.push_back({{plan.world_of(r), plan.seed_of(r)}, it->second.cost});
    }
  }
  std::sort(out.solved.begin(), out.solved.end());
  return out;
}

// The cells' scans, a cell a thread: 120,000 map lookups took 0.16 s on one thread.
std::vector<CellScan> scan_cells(const SweepPlan& plan, const std::vector<SweepCell>& cells,
                                 const RunRecords& records) {
  std::vector<CellScan> out(cells.size());
  ParallelFailure failure;  // bad_alloc
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t k = 0; k < int64_t(cells.size()); ++k)
    failure.guard(k, [&] { out[size_t(k)] = scan_cell(plan, cells[size_t(k)], records); });
  failure.rethrow_if_failed();
  return out;
}

}  // namespace

nlohmann::json sweep_summary(const SweepPlan& plan, const RunRecords& records,
                             const SweepTotals& totals, std::FILE* table) {
  nlohmann::json summary;
  summary["backend"] = backend_name(plan.backend);
  summary["threads"] = totals.threads;
  summary["iters"] = plan.base.iterations;
  summary["margin_m"] = double(plan.base.margin_m);
  summary["near"] = plan.near_name();
  summary["k_scale"] = double(plan.base.k_scale);
  summary["seeds"] = {plan.seed_first, plan.seed_end};
  summary["planned_now"] = totals.planned_now;
  summary["planning_ms_now"] = totals.planning_ms_now;
  summary["host_ms_now"] = {{"setup", totals.setup_ms_now},
                            {"batches_minus_planning", totals.batch_host_ms_now},
                            {"plan_batch_before", totals.batch_before_ms_now},
                            {"plan_batch_after", totals.batch_after_ms_now},
                            {"plan_batch_release", totals.batch_release_ms_now},
                            {"waiting_for_planned_ahead", totals.waiting_ms_now},
                            {"records", totals.records_ms_now},
                            {"storing", totals.storing_ms_now},
                            {"ompl_logs", totals.ompl_logs_ms_now},
                            {"to_summary", totals.to_summary_ms_now}};
  bool families = false;
  for (const SweepMap& m : plan.maps) families = families || m.is_family;
  if (families) summary["world_seed"] = plan.world_seed;

  nlohmann::json cells = nlohmann::json::array(), pairs = nlohmann::json::array();
  if (table)
    std::fprintf(table, "\n%-14s %-9s %-16s %8s %10s %9s %12s\n", "map", "planner",
                 "cost (m) +- 95%", "success", "ms/plan", "nodes", "edge checks");
  const std::vector<SweepCell> all = plan.cells();
  const std::vector<CellScan> scans = scan_cells(plan, all, records);
  for (size_t k = 0; k < all.size(); ++k) {
    const SweepCell& cell = all[k];
    const SweepMap& m = plan.maps[cell.map];
    const CellScan& sc = scans[k];
    const std::vector<double>&ms = sc.ms, &nodes = sc.nodes, &checks = sc.checks;
    const int64_t n = sc.runs, ok = int64_t(sc.costs.size());
    const MeanCi mc = mean_ci(sc.costs);
    const double rate = n ? double(ok) / double(n) : 0.0;
    nlohmann::json js = {{"map", m.name},
                         {"planner", planner_name(cell.planner)},
                         {"runs", n},
                         {"success_rate", rate},
                         {"cost_mean", mc.mean},
                         {"cost_ci95", mc.half_width},
                         {"cost_sd", mc.sd},
                         {"plan_ms_mean", mean_ci(ms).mean},
                         {"nodes_mean", mean_ci(nodes).mean},
                         {"edge_checks_mean", mean_ci(checks).mean}};
    if (m.is_family) js["worlds"] = m.worlds;
    cells.push_back(js);
    if (table)
      std::fprintf(table, "%-14s %-9s %7.2f +- %-5.2f %7.1f%% %10.2f %9.0f %12.0f\n",
                   m.name.c_str(), planner_name(cell.planner), mc.mean, mc.half_width, 100.0 * rate,
                   mean_ci(ms).mean, mean_ci(nodes).mean, mean_ci(checks).mean);
  }

  const std::vector<std::pair<PlannerKind, PlannerKind>> comparisons = {
      {PlannerKind::kRrt, PlannerKind::kRrtStar}, {PlannerKind::kRrtStar, PlannerKind::kInformed}};
  bool header = false;
  for (size_t mi = 0; mi < plan.maps.size(); ++mi) {
    const SweepMap& m = plan.maps[mi];
    for (const auto& cmp : comparisons) {
      const CellScan* ca = nullptr;
      const CellScan* cb = nullptr;
      for (size_t k = 0; k < all.size(); ++k) {
        if (all[k].map != mi) continue;
        if (all[k].planner == cmp.first) ca = &scans[k];
        if (all[k].planner == cmp.second) cb = &scans[k];
      }
      if (!ca || !cb) continue;
      // the (world, seed) pairs both solved, in their order (both lists are sorted by them)
      std::vector<double> va, vb;
      for (size_t i = 0, j = 0; i < ca->solved.size() && j < cb->solved.size();) {
        if (ca->solved[i].first < cb->solved[j].first) {
          ++i;
        } else if (cb->solved[j].first < ca->solved[i].first) {
          ++j;
        } else {
          va.push_back(ca->solved[i++].second);
          vb.push_back(cb->solved[j++].second);
        }
      }
      const PairedDiff pd = paired_diff(va, vb);
      const std::string label =
          std::string(planner_name(cmp.first)) + " - " + planner_name(cmp.second);
      pairs.push_back({{"map", m.name},
                       {"comparison", label},
                       {"pairs", pd.diff.n},
                       {"mean_diff", pd.diff.mean},
                       {"ci95", pd.diff.half_width},
                       {"t", pd.t}});
      if (table) {
        if (!header) std::fprintf(table, "\npaired on the same seeds (both solved):\n");
        header = true;
        std::fprintf(table, "%-14s %-19s %+7.2f +- %-5.2f (t = %.1f, %lld pairs)\n", m.name.c_str(),
                     label.c_str(), pd.diff.mean, pd.diff.half_width, pd.t,
                     static_cast<long long>(pd.diff.n));
      }
    }
  }
  summary["cells"] = cells;
  summary["paired"] = pairs;
  return summary;
}

}  // namespace aerobatch::cli
