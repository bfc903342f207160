// Aggregate measures of runs and the tests that go with them
// (src/stats/stats.hpp, "aggregates"): Agarwal et al. (NeurIPS 2021) as
// the rliable library computes them, SciPy's permutation test, Holm's
// correction.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "src/common/rng.hpp"
#include "src/stats/stats.hpp"

namespace exac::stats {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The 2.5th and 97.5th percentiles of sorted values, as numpy.percentile's
// default (linear interpolation between the closest ranks).
double percentile(const std::vector<double>& sorted, double q) {
  const double at = q / 100.0 * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<size_t>(std::floor(at));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (at - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

double difference_of_means(const std::vector<double>& pooled, const std::vector<size_t>& order, size_t n) {
  double a = 0, b = 0;
  for (size_t k = 0; k < order.size(); ++k) (k < n ? a : b) += pooled[order[k]];
  return a / static_cast<double>(n) - b / static_cast<double>(order.size() - n);
}

// C(n, k), or infinity past 2^53.
double choose(size_t n, size_t k) {
  double c = 1;
  for (size_t i = 1; i <= k; ++i) {
    c = c * static_cast<double>(n - k + i) / static_cast<double>(i);
    if (c > 9007199254740992.0) return std::numeric_limits<double>::infinity();
  }
  return std::round(c);
}

// Null statistics within this of the observed one count as equal to it: SciPy's relative 1e-14, or
// the rounding the sums of the n values (at most max_abs each) can carry, if larger. SciPy's alone
// misses ties of decimal rewards whose sums round differently (its p then differs from the exact one).
double tie_tolerance(double observed, const std::vector<double>& a, const std::vector<double>& b) {
  double max_abs = 0;
  for (double v : a) max_abs = std::max(max_abs, std::abs(v));
  for (double v : b) max_abs = std::max(max_abs, std::abs(v));
  const double n = static_cast<double>(a.size() + b.size());
  return std::max(std::abs(1e-14 * observed), 4.0 * n * std::numeric_limits<double>::epsilon() * max_abs);
}

// The null distribution of a permutation test, counted against the observed statistic.
struct NullTally {
  double observed, gamma;  // gamma: tie_tolerance
  int64_t below = 0, above = 0, count = 0;
  void add(double d) {
    below += d <= observed + gamma;
    above += d >= observed - gamma;
    ++count;
  }
  // Two-sided, as SciPy: randomised, the observed assignment counts as one of the permutations.
  TestResult result(bool exact) const {
    const double adjust = exact ? 0.0 : 1.0;
    const double less = (static_cast<double>(below) + adjust) / (static_cast<double>(count) + adjust);
    const double greater = (static_cast<double>(above) + adjust) / (static_cast<double>(count) + adjust);
    return {observed, std::min(1.0, 2.0 * std::min(less, greater))};
  }
};

}  // namespace

double iqm(const std::vector<double>& x) {
  if (x.empty()) throw std::invalid_argument("interquartile mean of an empty sample");
  std::vector<double> s = x;
  std::sort(s.begin(), s.end());
  const auto cut = static_cast<size_t>(0.25 * static_cast<double>(s.size()));
  return std::accumulate(s.begin() + static_cast<std::ptrdiff_t>(cut),
                         s.end() - static_cast<std::ptrdiff_t>(cut), 0.0) /
         static_cast<double>(s.size() - 2 * cut);
}

Interval stratified_bootstrap_ci95(const std::vector<std::vector<double>>& tasks, const Statistic& statistic,
                                   int64_t resamples, Rng& rng) {
  if (tasks.empty() || resamples <= 0)
    throw std::invalid_argument("stratified bootstrap: no tasks or resamples");
  size_t runs = 0;
  for (const auto& t : tasks) {
    if (t.empty()) throw std::invalid_argument("stratified bootstrap: a task without runs");
    runs += t.size();
  }
  std::vector<double> values(static_cast<size_t>(resamples)), draw(runs);
  for (auto& v : values) {
    size_t at = 0;
    for (const auto& t : tasks)
      for (size_t k = 0; k < t.size(); ++k)
        draw[at++] = t[static_cast<size_t>(rng.uniform() * static_cast<double>(t.size()))];
    v = statistic(draw);
  }
  std::sort(values.begin(), values.end());
  return {percentile(values, 2.5), percentile(values, 97.5)};
}

Interval iqm_bootstrap_ci95(const std::vector<std::vector<double>>& tasks, int64_t resamples, Rng& rng) {
  if (tasks.empty() || resamples <= 0)
    throw std::invalid_argument("stratified bootstrap: no tasks or resamples");
  // Every run once, sorted by score; a resample is how often it draws each run.
  std::vector<double> pooled;
  std::vector<size_t> first;  // each task's first index in pooled
  for (const auto& t : tasks) {
    if (t.empty()) throw std::invalid_argument("stratified bootstrap: a task without runs");
    first.push_back(pooled.size());
    pooled.insert(pooled.end(), t.begin(), t.end());
  }
  const size_t n = pooled.size(), cut = static_cast<size_t>(0.25 * static_cast<double>(n));
  std::vector<size_t> sorted(n);
  std::iota(sorted.begin(), sorted.end(), 0);
  std::stable_sort(sorted.begin(), sorted.end(), [&](size_t i, size_t j) { return pooled[i] < pooled[j]; });
  std::vector<double> values(static_cast<size_t>(resamples));
  std::vector<int64_t> count(n);
  for (auto& v : values) {
    std::fill(count.begin(), count.end(), 0);
    for (size_t k = 0; k < tasks.size(); ++k)  // the draws of stratified_bootstrap_ci95, in its order
      for (size_t d = 0; d < tasks[k].size(); ++d)
        ++count[first[k] + static_cast<size_t>(rng.uniform() * static_cast<double>(tasks[k].size()))];
    // The mean of positions [cut, n - cut) of the sorted resample.
    double sum = 0;
    size_t at = 0;
    for (size_t i : sorted)
      for (int64_t c = 0; c < count[i]; ++c, ++at)
        if (at >= cut && at < n - cut) sum += pooled[i];
    v = sum / static_cast<double>(n - 2 * cut);
  }
  std::sort(values.begin(), values.end());
  return {percentile(values, 2.5), percentile(values, 97.5)};
}

double probability_of_improvement(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.empty() || y.empty()) throw std::invalid_argument("probability of improvement of an empty sample");
  double wins = 0;
  for (double a : x)
    for (double b : y) wins += a > b ? 1.0 : (a == b ? 0.5 : 0.0);
  return wins / (static_cast<double>(x.size()) * static_cast<double>(y.size()));
}

TestResult permutation_test(const std::vector<double>& a, const std::vector<double>& b, int64_t permutations,
                            Rng& rng) {
  if (a.empty() || b.empty() || permutations <= 0)
    throw std::invalid_argument("permutation test: an empty sample or no permutations");
  std::vector<double> pooled = a;
  pooled.insert(pooled.end(), b.begin(), b.end());
  const size_t n = a.size(), total = pooled.size();
  std::vector<size_t> order(total);
  std::iota(order.begin(), order.end(), 0);
  const double observed = difference_of_means(pooled, order, n);
  NullTally tally{observed, tie_tolerance(observed, a, b)};
  const bool exact = choose(total, n) <= static_cast<double>(permutations);
  if (exact) {
    // Every assignment of n of the pooled values to the first sample, once.
    std::vector<bool> first(total, false);
    std::fill(first.begin(), first.begin() + static_cast<std::ptrdiff_t>(n), true);
    do {
      size_t at = 0, rest = n;
      for (size_t k = 0; k < total; ++k) (first[k] ? order[at++] : order[rest++]) = k;
      tally.add(difference_of_means(pooled, order, n));
    } while (std::prev_permutation(first.begin(), first.end()));
  } else {
    for (int64_t r = 0; r < permutations; ++r) {
      for (size_t k = total - 1; k > 0; --k)  // Fisher-Yates
        std::swap(order[k], order[static_cast<size_t>(rng.uniform() * static_cast<double>(k + 1))]);
      tally.add(difference_of_means(pooled, order, n));
    }
  }
  return tally.result(exact);
}

TestResult paired_t_test(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) throw std::invalid_argument("paired t-test of samples of different sizes");
  if (a.size() < 2) return {kNaN, kNaN};
  std::vector<double> d(a.size());
  for (size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
  const double m = mean(d), se = std::sqrt(sample_variance(d) / static_cast<double>(d.size()));
  if (se == 0) {
    // Every difference equal: scipy gives NaN when they are 0, +-inf otherwise.
    if (m == 0) return {kNaN, kNaN};
    return {m > 0 ? std::numeric_limits<double>::infinity() : -std::numeric_limits<double>::infinity(), 0.0};
  }
  const double t = m / se;
  return {t, two_sided_t_p(t, static_cast<double>(d.size() - 1))};
}

TestResult paired_permutation_test(const std::vector<double>& a, const std::vector<double>& b,
                                   int64_t permutations, Rng& rng) {
  if (a.size() != b.size())
    throw std::invalid_argument("paired permutation test of samples of different sizes");
  if (a.empty() || permutations <= 0)
    throw std::invalid_argument("paired permutation test: an empty sample or no permutations");
  const size_t n = a.size();
  // mean(a') - mean(b') with pair i swapped where swap[i], summed as the unswapped statistic is.
  std::vector<char> swap(n, 0);
  auto statistic = [&]() {
    double sa = 0, sb = 0;
    for (size_t i = 0; i < n; ++i) {
      sa += swap[i] ? b[i] : a[i];
      sb += swap[i] ? a[i] : b[i];
    }
    return sa / static_cast<double>(n) - sb / static_cast<double>(n);
  };
  const double observed = statistic();
  NullTally tally{observed, tie_tolerance(observed, a, b)};
  const bool exact = n < 63 && static_cast<double>(uint64_t{1} << n) <= static_cast<double>(permutations);
  if (exact) {
    for (uint64_t mask = 0; mask < (uint64_t{1} << n); ++mask) {
      for (size_t i = 0; i < n; ++i) swap[i] = static_cast<char>((mask >> i) & 1U);
      tally.add(statistic());
    }
  } else {
    for (int64_t r = 0; r < permutations; ++r) {
      for (size_t i = 0; i < n; ++i) swap[i] = static_cast<char>(rng.uniform() < 0.5);
      tally.add(statistic());
    }
  }
  return tally.result(exact);
}

Interval probability_of_improvement_ci95(const std::vector<double>& x, const std::vector<double>& y,
                                         int64_t resamples, Rng& rng) {
  if (x.empty() || y.empty() || resamples <= 0)
    throw std::invalid_argument("probability of improvement: an empty sample or no resamples");
  std::vector<double> values(static_cast<size_t>(resamples)), rx(x.size()), ry(y.size());
  for (auto& v : values) {
    for (auto& r : rx) r = x[static_cast<size_t>(rng.uniform() * static_cast<double>(x.size()))];
    for (auto& r : ry) r = y[static_cast<size_t>(rng.uniform() * static_cast<double>(y.size()))];
    v = probability_of_improvement(rx, ry);
  }
  std::sort(values.begin(), values.end());
  return {percentile(values, 2.5), percentile(values, 97.5)};
}

std::vector<double> holm_adjust(const std::vector<double>& p) {
  std::vector<size_t> order;  // the p-values that count (not NaN), smallest first
  for (size_t i = 0; i < p.size(); ++i)
    if (!std::isnan(p[i])) order.push_back(i);
  std::stable_sort(order.begin(), order.end(), [&](size_t i, size_t j) { return p[i] < p[j]; });
  const size_t m = order.size();
  std::vector<double> out(p.size(), kNaN);
  double running = 0;
  for (size_t r = 0; r < m; ++r) {
    running = std::max(running, std::min(1.0, static_cast<double>(m - r) * p[order[r]]));
    out[order[r]] = running;
  }
  return out;
}

std::vector<double> performance_profile(const std::vector<double>& scores, const std::vector<double>& taus) {
  if (scores.empty()) throw std::invalid_argument("performance profile of no runs");
  std::vector<double> out;
  for (double tau : taus) {
    const auto above = std::count_if(scores.begin(), scores.end(), [tau](double s) { return s > tau; });
    out.push_back(static_cast<double>(above) / static_cast<double>(scores.size()));
  }
  return out;
}

std::vector<Interval> performance_profile_ci95(const std::vector<double>& scores,
                                               const std::vector<double>& taus, int64_t resamples, Rng& rng) {
  if (scores.empty() || resamples <= 0)
    throw std::invalid_argument("performance profile: no runs or resamples");
  std::vector<std::vector<double>> values(taus.size(), std::vector<double>(static_cast<size_t>(resamples)));
  std::vector<double> draw(scores.size());
  for (size_t r = 0; r < static_cast<size_t>(resamples); ++r) {
    for (auto& d : draw) d = scores[static_cast<size_t>(rng.uniform() * static_cast<double>(scores.size()))];
    const auto profile = performance_profile(draw, taus);
    for (size_t t = 0; t < taus.size(); ++t) values[t][r] = profile[t];
  }
  std::vector<Interval> out;
  for (auto& v : values) {
    std::sort(v.begin(), v.end());
    out.push_back({percentile(v, 2.5), percentile(v, 97.5)});
  }
  return out;
}

}  // namespace exac::stats
