#pragma once
// Descriptive statistics and two-sample tests with scipy.stats' default
// definitions, so results can be cross-checked:
//   std          population standard deviation (numpy's default, ddof = 0)
//   skewness     biased, Fisher-Pearson g1 = m3 / m2^1.5 (scipy.stats.skew)
//   kurtosis     biased, Fisher's excess m4 / m2^2 - 3 (scipy.stats.kurtosis)
//                (both NaN for a constant sample, as scipy)
//   welch        Welch's unequal-variance t-test, two-sided
//                (scipy.stats.ttest_ind(a, b, equal_var=False))
//   mann_whitney U of the first sample, two-sided, asymptotic normal
//                approximation with tie and continuity correction
//                (scipy.stats.mannwhitneyu(a, b, method="asymptotic"))
// Distribution functions come from Boost.Math.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace exac {
class Rng;  // src/common/rng.hpp
}

namespace exac::stats {

struct Summary {
  size_t n = 0;
  double mean = 0, std = 0, min = 0, max = 0, skewness = 0, kurtosis = 0;
};

struct TestResult {
  double statistic = 0;
  double p_value = 0;
};

// Throws std::invalid_argument for an empty sample.
double mean(const std::vector<double>& x);  // NaN when empty
Summary summarize(const std::vector<double>& x);
double sample_variance(const std::vector<double>& x);  // ddof = 1; NaN for n < 2

TestResult welch_t_test(const std::vector<double>& a, const std::vector<double>& b);
TestResult mann_whitney_u(const std::vector<double>& a, const std::vector<double>& b);

// Two-sided tail probabilities: P(|T_df| >= |t|) and P(|Z| >= |z|).
double two_sided_t_p(double t, double df);
double two_sided_normal_p(double z);

// The comparison of two reward samples (a against b).
struct Comparison {
  Summary a, b;
  double mean_difference = 0;           // mean(a) - mean(b)
  double relative_improvement_pct = 0;  // 100 (mean(a) - mean(b)) / |mean(b)|
  double variance_ratio = 0;            // var(a) / var(b), sample variances
  TestResult welch_t, mann_whitney;
};
Comparison compare(const std::vector<double>& a, const std::vector<double>& b);

// ---- learning curves ----
// Trailing moving average over up to w values: out[i] = mean(x[max(0, i-w+1) .. i]).
std::vector<double> moving_average(const std::vector<double>& x, size_t w);
// The first episode (1-based) after which the 20-episode moving average of
// rewards stays within 5% of its final value (0 for no episodes).
int64_t convergence_episode(const std::vector<double>& rewards);

// Percentile bootstrap of the mean: `resamples` means of x resampled with
// replacement by rng (uniform draws), and their 2.5th and 97.5th percentiles.
struct Interval {
  double low = 0, high = 0;
};
Interval bootstrap_mean_ci95(const std::vector<double>& x, int64_t resamples, Rng& rng);
// Student's t interval of the mean: mean +- t(0.975, n - 1) s / sqrt(n)
// (scipy.stats.t.interval(0.95, n - 1, mean, sem)); NaN for n < 2.
Interval t_mean_ci95(const std::vector<double>& x);

}  // namespace exac::stats
