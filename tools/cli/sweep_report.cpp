#include "tools/cli/sweep_report.h"

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "planners/stats.h"

namespace aerobatch::cli {

namespace {

// cost of each successful run of a cell, by (world, seed)
std::map<std::pair<uint64_t, uint64_t>, double> solved_costs(const SweepPlan& plan,
                                                             const SweepCell& c,
                                                             const RunRecords& records) {
  std::map<std::pair<uint64_t, uint64_t>, double> out;
  for (int64_t r = 0; r < c.runs; ++r) {
    auto it = records.find(plan.key_of(c, r));
    if (it != records.end() && it->second.success)
      out[{plan.world_of(r), plan.seed_of(r)}] = it->second.cost;
  }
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
  for (const SweepCell& cell : all) {
    const SweepMap& m = plan.maps[cell.map];
    std::vector<double> c, ms, nodes, checks;
    int64_t n = 0, ok = 0;
    for (int64_t r = 0; r < cell.runs; ++r) {
      auto it = records.find(plan.key_of(cell, r));
      if (it == records.end()) continue;
      ++n;
      ms.push_back(it->second.plan_ms);
      nodes.push_back(double(it->second.nodes));
      checks.push_back(double(it->second.edge_checks));
      if (it->second.success) {
        ++ok;
        c.push_back(it->second.cost);
      }
    }
    const MeanCi mc = mean_ci(c);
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
      const SweepCell* ca = nullptr;
      const SweepCell* cb = nullptr;
      for (const SweepCell& cell : all) {
        if (cell.map != mi) continue;
        if (cell.planner == cmp.first) ca = &cell;
        if (cell.planner == cmp.second) cb = &cell;
      }
      if (!ca || !cb) continue;
      const auto costs_a = solved_costs(plan, *ca, records);
      const auto costs_b = solved_costs(plan, *cb, records);
      std::vector<double> va, vb;
      for (const auto& kv : costs_a) {
        auto it = costs_b.find(kv.first);
        if (it == costs_b.end()) continue;
        va.push_back(kv.second);
        vb.push_back(it->second);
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
