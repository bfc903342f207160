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
#include <functional>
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

double mean(const std::vector<double>& x);  // NaN when empty
// Throws std::invalid_argument for an empty sample.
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
// Welch's interval of mean(a) - mean(b): the difference +- t(0.975, df) sqrt(va / na + vb / nb) with
// the Welch-Satterthwaite df of welch_t_test, the interval that goes with its p (R's
// t.test(a, b) conf.int; scipy.stats.t.interval(0.95, df, diff, se)); NaN when either sample has
// fewer than 2 values, the difference itself when neither varies.
Interval welch_difference_ci95(const std::vector<double>& a, const std::vector<double>& b);

// ---- aggregates of runs (src/stats/aggregate.cpp) ----
// Agarwal et al., "Deep Reinforcement Learning at the Edge of the
// Statistical Precipice" (NeurIPS 2021), as the rliable library defines
// them, and the tests a study corrects over its comparisons.
//
// Interquartile mean: the mean of the scores left after int(0.25 n) are cut
// from each end of the sorted sample (scipy.stats.trim_mean(x, 0.25)).
double iqm(const std::vector<double>& x);
using Statistic = std::function<double(const std::vector<double>&)>;
// A 95% percentile interval of statistic(runs) by the stratified bootstrap:
// each resample draws, within every task, as many of its runs as it has
// (with replacement), and pools the draws; the interval runs from the 2.5th
// to the 97.5th percentile of the resampled statistics (numpy's linear
// interpolation). One task: the ordinary bootstrap over runs.
Interval stratified_bootstrap_ci95(const std::vector<std::vector<double>>& tasks, const Statistic& statistic,
                                   int64_t resamples, Rng& rng);
// The same for the interquartile mean, in O(runs) a resample instead of a
// sort: the same draws from rng, the same interval.
Interval iqm_bootstrap_ci95(const std::vector<std::vector<double>>& tasks, int64_t resamples, Rng& rng);
// P(X > Y) + P(X = Y) / 2 for a run X of x and a run Y of y, over every
// pair: the Mann-Whitney U of x divided by n m (rliable's
// probability_of_improvement on one task).
double probability_of_improvement(const std::vector<double>& x, const std::vector<double>& y);
// Two-sided permutation test of mean(a) - mean(b), as
// scipy.stats.permutation_test(..., permutation_type="independent"): every
// relabelling when there are at most `permutations` of them (exact), else
// `permutations` random ones drawn by rng, the observed one counted once
// more. statistic: the observed difference.
TestResult permutation_test(const std::vector<double>& a, const std::vector<double>& b, int64_t permutations,
                            Rng& rng);
// Paired samples (a[i] and b[i] share their seed, so that pair i is one unit).
// Student's t of the paired differences a[i] - b[i], two-sided
// (scipy.stats.ttest_rel(a, b)); NaN for fewer than 2 pairs.
TestResult paired_t_test(const std::vector<double>& a, const std::vector<double>& b);
// The permutation test of mean(a) - mean(b) that swaps a[i] and b[i] within
// pairs, as scipy.stats.permutation_test(..., permutation_type="samples"):
// all 2^n swaps when there are at most `permutations` of them (exact), else
// `permutations` random ones by rng (each pair swapped with probability 1/2).
TestResult paired_permutation_test(const std::vector<double>& a, const std::vector<double>& b,
                                   int64_t permutations, Rng& rng);
// A 95% percentile interval of probability_of_improvement(x, y), resampling
// the runs of x and of y independently (rliable's
// StratifiedIndependentBootstrap on one task).
Interval probability_of_improvement_ci95(const std::vector<double>& x, const std::vector<double>& y,
                                         int64_t resamples, Rng& rng);
// Holm's step-down adjusted p-values, in the order given (NaN entries stay
// NaN and do not count among the m comparisons).
std::vector<double> holm_adjust(const std::vector<double>& p);
// A performance profile: for each threshold tau, the share of runs that score above tau.
std::vector<double> performance_profile(const std::vector<double>& scores, const std::vector<double>& taus);
// Its pointwise 95% percentile intervals by the bootstrap over runs (rliable
// draws its profile bands so): one resample of the runs serves every tau.
std::vector<Interval> performance_profile_ci95(const std::vector<double>& scores,
                                               const std::vector<double>& taus, int64_t resamples, Rng& rng);

}  // namespace exac::stats
