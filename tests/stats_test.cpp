// Statistics against hand-worked cases and published table values.
#include "src/common/rng.hpp"
#include "src/stats/stats.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace exac::stats {
namespace {

TEST(Summary, MomentsOfAHandWorkedSample) {
  // [1, 2, 3, 10]: mean 4, deviations -3 -2 -1 6; m2 = 12.5, m3 = 45, m4 = 348.5.
  const Summary s = summarize({1, 2, 3, 10});
  EXPECT_EQ(s.n, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 4.0);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(12.5));
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 10.0);
  EXPECT_NEAR(s.skewness, 45.0 / std::pow(12.5, 1.5), 1e-12);  // 1.01823
  EXPECT_NEAR(s.kurtosis, 348.5 / 156.25 - 3.0, 1e-12);        // -0.7696
  EXPECT_NEAR(sample_variance({1, 2, 3, 10}), 50.0 / 3.0, 1e-12);
}

TEST(Summary, ConstantAndTinySamples) {
  const Summary c = summarize({500, 500, 500});
  EXPECT_EQ(c.std, 0.0);
  EXPECT_TRUE(std::isnan(c.skewness));
  EXPECT_TRUE(std::isnan(c.kurtosis));
  const Summary one = summarize({7});
  EXPECT_EQ(one.mean, 7.0);
  EXPECT_TRUE(std::isnan(sample_variance({7})));
  EXPECT_THROW(summarize({}), std::invalid_argument);
}

TEST(Distributions, TwoSidedTailsAtTableValues) {
  // Student's t table: t_{0.975, 10} = 2.228139, t_{0.995, 5} = 4.032143; normal z_{0.975} = 1.959964.
  EXPECT_NEAR(two_sided_t_p(2.228138851986, 10), 0.05, 1e-9);
  EXPECT_NEAR(two_sided_t_p(-4.032142983557, 5), 0.01, 1e-9);
  EXPECT_NEAR(two_sided_normal_p(1.959963984540), 0.05, 1e-9);
  EXPECT_NEAR(two_sided_normal_p(0.0), 1.0, 1e-12);
  EXPECT_EQ(two_sided_t_p(INFINITY, 3), 0.0);
}

TEST(Welch, HandWorkedExample) {
  // a = 1..5, b = 2, 4, ..., 10: means 3 and 6, sample variances 2.5 and 10.
  // se^2 = 0.5 + 2 = 2.5, t = -3 / sqrt(2.5) = -1.897367,
  // df = 2.5^2 / (0.5^2 / 4 + 2^2 / 4) = 5.882353.
  const TestResult r = welch_t_test({1, 2, 3, 4, 5}, {2, 4, 6, 8, 10});
  EXPECT_NEAR(r.statistic, -3.0 / std::sqrt(2.5), 1e-12);
  EXPECT_NEAR(r.p_value, two_sided_t_p(-3.0 / std::sqrt(2.5), 6.25 / 1.0625), 1e-12);
  EXPECT_GT(r.p_value, 0.10);  // |t| < t_{0.95, 5.88} ~ 1.95
  EXPECT_LT(r.p_value, 0.12);
  // Symmetric: swapping the samples flips the sign only.
  const TestResult s = welch_t_test({2, 4, 6, 8, 10}, {1, 2, 3, 4, 5});
  EXPECT_DOUBLE_EQ(s.statistic, -r.statistic);
  EXPECT_DOUBLE_EQ(s.p_value, r.p_value);
}

TEST(Welch, EqualAndConstantSamples) {
  const TestResult same = welch_t_test({1, 2, 3}, {1, 2, 3});
  EXPECT_EQ(same.statistic, 0.0);
  EXPECT_NEAR(same.p_value, 1.0, 1e-12);
  EXPECT_TRUE(std::isnan(welch_t_test({5, 5}, {5, 5}).p_value));
  const TestResult apart = welch_t_test({5, 5, 5}, {3, 3, 3});
  EXPECT_TRUE(std::isinf(apart.statistic));
  EXPECT_EQ(apart.p_value, 0.0);
  EXPECT_TRUE(std::isnan(welch_t_test({1}, {2, 3}).p_value));
}

TEST(MannWhitney, SeparatedSamplesWithoutTies) {
  // a = 1, 2, 3 below b = 4, 5, 6: U1 = 0, U2 = 9, mu = 4.5,
  // sigma = sqrt(9 / 12 * 7), z = (9 - 4.5 - 0.5) / sigma = 1.745743.
  const TestResult r = mann_whitney_u({1, 2, 3}, {4, 5, 6});
  EXPECT_EQ(r.statistic, 0.0);
  EXPECT_NEAR(r.p_value, two_sided_normal_p(4.0 / std::sqrt(5.25)), 1e-12);
  EXPECT_NEAR(r.p_value, 0.080856, 1e-5);
  EXPECT_EQ(mann_whitney_u({4, 5, 6}, {1, 2, 3}).statistic, 9.0);  // U of the first sample
}

TEST(MannWhitney, TiesUseAverageRanksAndTheTieCorrection) {
  // Combined 1, 2, 2, 2, 3, 3: ranks 1, 3, 3, 3, 5.5, 5.5. R1 = 7, U1 = 1, U2 = 8;
  // tie term (27 - 3) + (8 - 2) = 30 = n (n - 1): sigma = sqrt(9 / 12 * (7 - 1)).
  const TestResult r = mann_whitney_u({1, 2, 2}, {2, 3, 3});
  EXPECT_EQ(r.statistic, 1.0);
  EXPECT_NEAR(r.p_value, two_sided_normal_p(3.0 / std::sqrt(4.5)), 1e-12);  // 0.157299
  EXPECT_NEAR(r.p_value, 0.157299, 1e-5);
  const TestResult all_tied = mann_whitney_u({500, 500}, {500, 500, 500});
  EXPECT_EQ(all_tied.statistic, 3.0);
  EXPECT_EQ(all_tied.p_value, 1.0);
}

TEST(Compare, DifferencesAndRatios) {
  const Comparison c = compare({28, 30, 26, 32}, {10, 12, 11, 11});
  EXPECT_DOUBLE_EQ(c.mean_difference, 29.0 - 11.0);
  EXPECT_DOUBLE_EQ(c.relative_improvement_pct, 100.0 * 18.0 / 11.0);
  EXPECT_NEAR(c.variance_ratio, (20.0 / 3.0) / (2.0 / 3.0), 1e-12);
  EXPECT_LT(c.welch_t.p_value, 0.01);
  EXPECT_EQ(c.mann_whitney.statistic, 16.0);
  EXPECT_TRUE(std::isnan(compare({1, 2}, {0, 0}).relative_improvement_pct));
}

// t(0.975, 4) = 2.7764451051977987 (tables); sem of 1..5 = sqrt(2.5 / 5).
TEST(TInterval, IsTheStudentTIntervalOfTheMean) {
  const Interval ci = t_mean_ci95({1, 2, 3, 4, 5});
  const double half = 2.7764451051977987 * std::sqrt(0.5);
  EXPECT_NEAR(ci.low, 3 - half, 1e-9);
  EXPECT_NEAR(ci.high, 3 + half, 1e-9);
  EXPECT_TRUE(std::isnan(t_mean_ci95({1}).low));
}

TEST(TInterval, WelchIntervalGoesWithWelchsTest) {
  // The hand-worked sample of Welch.HandWorkedExample: difference -3, se^2 = 2.5, df = 6.25 / 1.0625;
  // scipy.stats.t.ppf(0.975, df) = 2.4588237068884107.
  const Interval ci = welch_difference_ci95({1, 2, 3, 4, 5}, {2, 4, 6, 8, 10});
  const double half = 2.4588237068884107 * std::sqrt(2.5);
  // Boost's t quantile at a fractional df agrees with SciPy's to about 1e-9 relative.
  EXPECT_NEAR(ci.low, -3 - half, 1e-8);
  EXPECT_NEAR(ci.high, -3 + half, 1e-8);
  // It excludes 0 exactly when Welch's p is below 0.05.
  const std::vector<double> x{10, 11, 12, 13}, y{1, 2, 3, 4, 9};
  EXPECT_GT(welch_difference_ci95(x, y).low, 0.0);
  EXPECT_LT(welch_t_test(x, y).p_value, 0.05);
  // Neither sample varies: the difference itself; fewer than 2 values: NaN.
  const Interval point = welch_difference_ci95({5, 5, 5}, {3, 3});
  EXPECT_EQ(point.low, 2.0);
  EXPECT_EQ(point.high, 2.0);
  EXPECT_TRUE(std::isnan(welch_difference_ci95({1}, {2, 3}).low));
}

// scipy.stats.trim_mean(range(1, 11), 0.25) = 5.5: int(2.5) = 2 cut from each end.
TEST(Aggregates, InterquartileMeanIsScipysTrimMean) {
  EXPECT_DOUBLE_EQ(iqm({10, 1, 9, 2, 8, 3, 7, 4, 6, 5}), 5.5);
  EXPECT_DOUBLE_EQ(iqm({1, 2, 3}), 2.0);  // int(0.75) = 0: nothing cut
  EXPECT_DOUBLE_EQ(iqm({0, 100, 1, 2}), 1.5);
  EXPECT_THROW(iqm({}), std::invalid_argument);
}

TEST(Aggregates, ProbabilityOfImprovementCountsTiesAsHalf) {
  EXPECT_DOUBLE_EQ(probability_of_improvement({2, 3}, {1, 2}), (1 + 0.5 + 1 + 1) / 4.0);
  EXPECT_DOUBLE_EQ(probability_of_improvement({5}, {5}), 0.5);
  // The Mann-Whitney U of the first sample over n m.
  const std::vector<double> a{3, 1, 4, 1, 5}, b{9, 2, 6, 5};
  EXPECT_DOUBLE_EQ(probability_of_improvement(a, b), mann_whitney_u(a, b).statistic / 20.0);
}

// Exact: of the C(4, 2) = 6 relabellings of {1, 2} against {3, 4}, the
// differences are -2, -1, 0, 0, 1, 2; |d| >= 2 twice, so p = 2 min(1/6, 1) = 1/3.
TEST(Aggregates, ExactPermutationTestEnumeratesEveryRelabelling) {
  Rng rng(0);
  const TestResult r = permutation_test({1, 2}, {3, 4}, 1000, rng);
  EXPECT_DOUBLE_EQ(r.statistic, -2.0);
  EXPECT_DOUBLE_EQ(r.p_value, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(permutation_test({1, 2}, {1, 2}, 1000, rng).p_value, 1.0);
  // Randomised (6 > 5 permutations): the observed labelling counts once more, so p >= 2 / 6.
  const TestResult random = permutation_test({1, 2}, {3, 4}, 5, rng);
  EXPECT_GE(random.p_value, 2.0 / 6.0);
  EXPECT_LE(random.p_value, 1.0);
}

// p = (0.01, 0.04, 0.03, 0.005): sorted 0.005 x 4, 0.01 x 3, 0.03 x 2, 0.04 x 1,
// then the running maximum: 0.02, 0.03, 0.06, 0.06.
TEST(Aggregates, HolmAdjustsStepDownInTheGivenOrder) {
  const auto q = holm_adjust({0.01, 0.04, 0.03, 0.005});
  ASSERT_EQ(q.size(), 4u);
  EXPECT_NEAR(q[0], 0.03, 1e-15);
  EXPECT_NEAR(q[1], 0.06, 1e-15);
  EXPECT_NEAR(q[2], 0.06, 1e-15);
  EXPECT_NEAR(q[3], 0.02, 1e-15);
  const auto with_nan = holm_adjust({0.5, NAN, 0.4});
  EXPECT_DOUBLE_EQ(with_nan[0], 0.8);
  EXPECT_TRUE(std::isnan(with_nan[1]));
  EXPECT_DOUBLE_EQ(with_nan[2], 0.8);
  EXPECT_DOUBLE_EQ(holm_adjust({0.9, 0.8})[0], 1.0);  // capped at 1
}

TEST(Aggregates, StratifiedBootstrapResamplesWithinEachTask) {
  Rng rng(3);
  // Constant tasks: every resample is the same pooled sample.
  const Interval same = stratified_bootstrap_ci95({{1, 1}, {5, 5, 5}}, iqm, 200, rng);
  EXPECT_DOUBLE_EQ(same.low, iqm({1, 1, 5, 5, 5}));
  EXPECT_DOUBLE_EQ(same.high, same.low);
  const Interval ci = stratified_bootstrap_ci95({{0, 1, 2, 3, 4, 5, 6, 7, 8, 9}}, mean, 2000, rng);
  EXPECT_LT(ci.low, 4.5);
  EXPECT_GT(ci.high, 4.5);
  EXPECT_GT(ci.low, 2.0);
  EXPECT_LT(ci.high, 7.0);
}

TEST(Aggregates, IqmBootstrapIsTheStratifiedBootstrapOfTheIqm) {
  const std::vector<std::vector<double>> tasks{{3, 1, 4, 1, 5, 9, 2, 6}, {5, 3, 5}, {8, 9, 7, 9, 3, 2, 3}};
  Rng a(11), b(11);
  const Interval fast = iqm_bootstrap_ci95(tasks, 500, a), generic = stratified_bootstrap_ci95(tasks, iqm, 500, b);
  EXPECT_EQ(fast.low, generic.low);
  EXPECT_EQ(fast.high, generic.high);
  EXPECT_LT(fast.low, fast.high);
}

TEST(Aggregates, PerformanceProfileIsTheShareAboveEachThreshold) {
  const auto p = performance_profile({100, 200, 300, 500}, {0, 150, 300, 500});
  EXPECT_EQ(p, (std::vector<double>{1.0, 0.75, 0.25, 0.0}));
}

// d = (1, 2, 3): mean 2, s = 1, t = 2 / (1 / sqrt 3) on 2 degrees of freedom;
// scipy.stats.ttest_rel([5, 7, 9], [4, 5, 6]).pvalue = 0.07417990022744853.
TEST(Paired, TTestOfTheDifferences) {
  const TestResult r = paired_t_test({5, 7, 9}, {4, 5, 6});
  EXPECT_NEAR(r.statistic, 2.0 * std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(r.p_value, 0.07417990022744853, 1e-12);
  const TestResult shifted = paired_t_test({2, 3, 4}, {1, 2, 3});  // every difference 1: scipy's +inf, p 0
  EXPECT_TRUE(std::isinf(shifted.statistic) && shifted.statistic > 0);
  EXPECT_EQ(shifted.p_value, 0.0);
  EXPECT_TRUE(std::isnan(paired_t_test({1, 2}, {1, 2}).p_value));
  EXPECT_TRUE(std::isnan(paired_t_test({1}, {0}).p_value));
  EXPECT_THROW(paired_t_test({1, 2}, {1}), std::invalid_argument);
}

// d = (2, 3): the 4 swaps give mean differences 2.5, 0.5, -0.5, -2.5; one is
// at least the observed 2.5 and all four at most it, so p = 2 min(1/4, 1) = 0.5.
TEST(Paired, ExactPermutationTestSwapsWithinPairs) {
  Rng rng(0);
  const TestResult r = paired_permutation_test({3, 4}, {1, 1}, 4, rng);
  EXPECT_DOUBLE_EQ(r.statistic, 2.5);
  EXPECT_DOUBLE_EQ(r.p_value, 0.5);
  EXPECT_DOUBLE_EQ(paired_permutation_test({1, 2}, {1, 2}, 100, rng).p_value, 1.0);
  // Randomised (3 < 4 swaps): the observed assignment counts once more, so p >= 2 / 4.
  const TestResult random = paired_permutation_test({3, 4}, {1, 1}, 3, rng);
  EXPECT_GE(random.p_value, 0.5);
  EXPECT_LE(random.p_value, 1.0);
  EXPECT_THROW(paired_permutation_test({1, 2}, {1}, 10, rng), std::invalid_argument);
}

TEST(Aggregates, ProbabilityOfImprovementIntervalResamplesBothSides) {
  Rng rng(1);
  const Interval always = probability_of_improvement_ci95({1, 2, 3}, {0, 0, 0}, 500, rng);
  EXPECT_EQ(always.low, 1.0);
  EXPECT_EQ(always.high, 1.0);
  const Interval mixed = probability_of_improvement_ci95({1, 2, 3, 4}, {2, 3}, 2000, rng);
  const double point = probability_of_improvement({1, 2, 3, 4}, {2, 3});
  EXPECT_LE(mixed.low, point);
  EXPECT_GE(mixed.high, point);
  EXPECT_LT(mixed.low, mixed.high);
}

TEST(Aggregates, PerformanceProfileBandsHoldTheProfile) {
  Rng rng(2);
  const std::vector<double> scores = {1, 2, 3}, taus = {0, 2, 5};
  const auto band = performance_profile_ci95(scores, taus, 2000, rng);
  const auto point = performance_profile(scores, taus);
  ASSERT_EQ(band.size(), 3u);
  EXPECT_EQ(band[0].low, 1.0);   // every resample is above 0 ...
  EXPECT_EQ(band[2].high, 0.0);  // ... and none above 5
  EXPECT_LE(band[1].low, point[1]);
  EXPECT_GE(band[1].high, point[1]);
  EXPECT_LT(band[1].low, band[1].high);
}

}  // namespace
}  // namespace exac::stats
