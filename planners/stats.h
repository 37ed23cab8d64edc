// Small statistics for planner sweeps: mean with a 95 % confidence interval from the t
// distribution, and paired comparisons on the same seeds.
#pragma once

#include <cstdint>
#include <vector>

namespace aerobatch {

// The 0.975 quantile of Student's t with df degrees of freedom (two-sided 95 %): a table for
// df 1..30 (3 decimals, the standard tables), the Cornish-Fisher expansion of the normal quantile
// in 1/df (Abramowitz and Stegun 26.7.5, four terms; error < 2e-4 for df > 30) up to df 1000, and
// the normal quantile 1.959964 beyond. df < 1 returns 0.
double t_quantile_975(int64_t df);

struct MeanCi {
  int64_t n = 0;
  double mean = 0.0, sd = 0.0;
  double half_width = 0.0;  // t_{0.975, n-1} * sd / sqrt(n); 0 when n < 2
};

MeanCi mean_ci(const std::vector<double>& v);

struct PairedDiff {
  MeanCi diff;     // of a[i] - b[i]
  double t = 0.0;  // mean / (sd / sqrt(n)); 0 when the sd is 0 and the mean is 0
};

PairedDiff paired_diff(const std::vector<double>& a, const std::vector<double>& b);

// Two independent samples (Welch): mean(a) - mean(b), its standard error, the
// Welch-Satterthwaite degrees of freedom (rounded down: a wider interval) and the 95 % half
// width t_{0.975, df} * se. For samples with no pairing, such as two planners' runs drawn from
// unrelated random streams.
struct WelchDiff {
  double diff = 0.0, se = 0.0, half_width = 0.0, t = 0.0;
  int64_t df = 0;
};

WelchDiff welch_diff(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace aerobatch
