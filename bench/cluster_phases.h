// Where a cluster EDT launch's time goes, from the phase clocks of detail::ClusterVariant::
// phase_clocks (envs/esdf.h): per block, the time of each phase, grouped by how the block ran
// (columns pushed or pulled, planes it computed); per cluster, the critical path: until the last
// block has its plane's passes 1 and 2 done, until the last block has its columns, until the
// last has finished pass 3. The clocks are the GPU's global timer, one clock for every SM, so
// blocks of a cluster compare. Host code: bench_esdf --phases prints it, tests/test_cluster_phases
// checks it on made-up clocks.
#pragma once

#include <algorithm>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace aerobatch::bench {

constexpr int kPhaseSlots = 9;  // envs/esdf.h detail::kClusterPhaseSlots: 8 clocks and the tag
constexpr int kPhases = 8;
inline const char* const kPhaseNames[kPhases] = {"start",  "staged",  "dealt",  "pass 1",
                                                 "pass 2", "columns", "pass 3", "end"};

// The q-quantile (0 <= q <= 1) of `v` by nearest rank on a sorted copy; 0 for none.
inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t k = size_t(q * double(v.size() - 1) + 0.5);
  return v[std::min(k, v.size() - 1)];
}

struct PhaseGroup {
  bool pushed = false;
  int planes = 0;  // computed planes of the block
  int blocks = 0;
  double median_ns[kPhases] = {}, p90_ns[kPhases] = {};  // [0] unused: phase i ends at clock i
};

struct ClusterPath {
  int clusters = 0;
  // medians over the clusters, ns: first start to the last block's pass 2; the last pass 2 to
  // the last block's columns; the last columns to the last pass 3; first start to the last end
  double to_last_pass2 = 0, to_last_columns = 0, to_last_pass3 = 0, total = 0;
};

struct PhaseReport {
  std::vector<PhaseGroup> groups;  // by (pushed, planes)
  ClusterPath path;
};

// clocks: kPhaseSlots values a block, blocks of a cluster consecutive (`cluster` of them).
inline PhaseReport summarize_phases(const std::vector<long long>& clocks, int cluster) {
  if (cluster <= 0 || clocks.size() % size_t(kPhaseSlots) != 0 ||
      (clocks.size() / kPhaseSlots) % size_t(cluster) != 0)
    throw std::invalid_argument("summarize_phases: " + std::to_string(clocks.size()) +
                                " values are not whole clusters of " + std::to_string(cluster) +
                                " blocks of " + std::to_string(kPhaseSlots));
  const size_t blocks = clocks.size() / kPhaseSlots;
  std::map<std::pair<bool, int>, std::vector<size_t>> by_group;
  for (size_t b = 0; b < blocks; ++b) {
    const long long tag = clocks[b * kPhaseSlots + kPhaseSlots - 1];
    by_group[{tag >= 256, int(tag % 256)}].push_back(b);
  }
  PhaseReport r;
  for (const auto& [key, members] : by_group) {
    PhaseGroup g;
    g.pushed = key.first;
    g.planes = key.second;
    g.blocks = int(members.size());
    for (int i = 1; i < kPhases; ++i) {
      std::vector<double> d;
      d.reserve(members.size());
      for (size_t b : members)
        d.push_back(double(clocks[b * kPhaseSlots + i] - clocks[b * kPhaseSlots + i - 1]));
      g.median_ns[i] = quantile(d, 0.5);
      g.p90_ns[i] = quantile(d, 0.9);
    }
    r.groups.push_back(g);
  }
  std::vector<double> pass2, columns, pass3, total;
  for (size_t c = 0; c < blocks / size_t(cluster); ++c) {
    long long start = 0, last[kPhases] = {};
    for (int k = 0; k < cluster; ++k) {
      const long long* t = &clocks[(c * cluster + k) * kPhaseSlots];
      start = k == 0 ? t[0] : std::min(start, t[0]);
      for (int i = 0; i < kPhases; ++i) last[i] = k == 0 ? t[i] : std::max(last[i], t[i]);
    }
    pass2.push_back(double(last[4] - start));
    columns.push_back(double(last[5] - last[4]));
    pass3.push_back(double(last[6] - last[5]));
    total.push_back(double(last[7] - start));
  }
  r.path.clusters = int(blocks / size_t(cluster));
  r.path.to_last_pass2 = quantile(pass2, 0.5);
  r.path.to_last_columns = quantile(columns, 0.5);
  r.path.to_last_pass3 = quantile(pass3, 0.5);
  r.path.total = quantile(total, 0.5);
  return r;
}

}  // namespace aerobatch::bench
