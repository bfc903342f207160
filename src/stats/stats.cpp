#include "src/stats/stats.hpp"

#include <algorithm>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "src/common/rng.hpp"

namespace exac::stats {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

double mean(const std::vector<double>& x) {
  return x.empty() ? NAN : std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(x.size());
}

Summary summarize(const std::vector<double>& x) {
  if (x.empty()) throw std::invalid_argument("statistics of an empty sample");
  Summary s;
  s.n = x.size();
  s.mean = mean(x);
  double m2 = 0, m3 = 0, m4 = 0;
  for (double v : x) {
    const double d = v - s.mean;
    m2 += d * d;
    m3 += d * d * d;
    m4 += d * d * d * d;
  }
  const double n = static_cast<double>(x.size());
  m2 /= n;
  m3 /= n;
  m4 /= n;
  s.std = std::sqrt(m2);
  s.min = *std::min_element(x.begin(), x.end());
  s.max = *std::max_element(x.begin(), x.end());
  // As scipy: a variance at rounding level of the mean counts as zero.
  const double resolution = 1e-15 * std::abs(s.mean);
  const bool constant = m2 <= resolution * resolution;
  s.skewness = constant ? kNaN : m3 / std::pow(m2, 1.5);
  s.kurtosis = constant ? kNaN : m4 / (m2 * m2) - 3.0;
  return s;
}

double sample_variance(const std::vector<double>& x) {
  if (x.size() < 2) return kNaN;
  const double m = mean(x);
  double ss = 0;
  for (double v : x) ss += (v - m) * (v - m);
  return ss / static_cast<double>(x.size() - 1);
}

double two_sided_t_p(double t, double df) {
  if (std::isnan(t) || std::isnan(df) || df <= 0) return kNaN;
  if (std::isinf(t)) return 0.0;
  const boost::math::students_t dist(df);
  return std::min(1.0, 2.0 * boost::math::cdf(boost::math::complement(dist, std::abs(t))));
}

double two_sided_normal_p(double z) {
  if (std::isnan(z)) return kNaN;
  if (std::isinf(z)) return 0.0;
  const boost::math::normal dist(0.0, 1.0);
  return std::min(1.0, 2.0 * boost::math::cdf(boost::math::complement(dist, std::abs(z))));
}

namespace {
// What Welch's test and interval share: the difference of means, its squared standard error and the
// Welch-Satterthwaite degrees of freedom (NaN when neither sample varies).
struct WelchParts {
  double diff = 0, se2 = 0, df = 0;
};
WelchParts welch_parts(const std::vector<double>& a, const std::vector<double>& b) {
  const double va = sample_variance(a) / static_cast<double>(a.size());
  const double vb = sample_variance(b) / static_cast<double>(b.size());
  const double se2 = va + vb;
  const double df =
      se2 * se2 / (va * va / static_cast<double>(a.size() - 1) + vb * vb / static_cast<double>(b.size() - 1));
  return {mean(a) - mean(b), se2, se2 == 0 ? kNaN : df};
}
}  // namespace

TestResult welch_t_test(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() < 2 || b.size() < 2) return {kNaN, kNaN};
  const WelchParts w = welch_parts(a, b);
  if (w.se2 == 0) {
    // Both samples constant: scipy gives NaN for equal means, +-inf otherwise.
    if (w.diff == 0) return {kNaN, kNaN};
    return {w.diff > 0 ? std::numeric_limits<double>::infinity() : -std::numeric_limits<double>::infinity(),
            0.0};
  }
  const double t = w.diff / std::sqrt(w.se2);
  return {t, two_sided_t_p(t, w.df)};
}

Interval welch_difference_ci95(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() < 2 || b.size() < 2) return {kNaN, kNaN};
  const WelchParts w = welch_parts(a, b);
  if (w.se2 == 0) return {w.diff, w.diff};
  const double half = boost::math::quantile(boost::math::students_t(w.df), 0.975) * std::sqrt(w.se2);
  return {w.diff - half, w.diff + half};
}

TestResult mann_whitney_u(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.empty() || b.empty()) throw std::invalid_argument("Mann-Whitney U of an empty sample");
  const size_t n1 = a.size(), n2 = b.size(), n = n1 + n2;
  std::vector<std::pair<double, int>> all;
  all.reserve(n);
  for (double v : a) all.emplace_back(v, 0);
  for (double v : b) all.emplace_back(v, 1);
  std::sort(all.begin(), all.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  double rank_sum_a = 0, tie_term = 0;
  for (size_t i = 0; i < n;) {
    size_t j = i;
    while (j < n && all[j].first == all[i].first) ++j;
    const double avg_rank = (static_cast<double>(i + 1) + static_cast<double>(j)) / 2.0;  // ranks i+1..j
    for (size_t k = i; k < j; ++k)
      if (all[k].second == 0) rank_sum_a += avg_rank;
    const double t = static_cast<double>(j - i);
    tie_term += t * t * t - t;
    i = j;
  }
  const double dn1 = static_cast<double>(n1), dn2 = static_cast<double>(n2), dn = static_cast<double>(n);
  const double u1 = rank_sum_a - dn1 * (dn1 + 1) / 2.0;
  const double u2 = dn1 * dn2 - u1;
  const double mu = dn1 * dn2 / 2.0;
  const double sigma = std::sqrt(dn1 * dn2 / 12.0 * ((dn + 1) - tie_term / (dn * (dn - 1))));
  if (!(sigma > 0)) return {u1, 1.0};                      // every value tied
  const double z = (std::max(u1, u2) - mu - 0.5) / sigma;  // continuity correction
  const boost::math::normal normal(0.0, 1.0);
  const double p = 2.0 * boost::math::cdf(boost::math::complement(normal, z));
  return {u1, std::clamp(p, 0.0, 1.0)};
}

Comparison compare(const std::vector<double>& a, const std::vector<double>& b) {
  Comparison c;
  c.a = summarize(a);
  c.b = summarize(b);
  c.mean_difference = c.a.mean - c.b.mean;
  c.relative_improvement_pct = c.b.mean != 0 ? 100.0 * c.mean_difference / std::abs(c.b.mean) : kNaN;
  const double vb = sample_variance(b);
  c.variance_ratio = vb > 0 ? sample_variance(a) / vb : kNaN;
  c.welch_t = welch_t_test(a, b);
  c.mann_whitney = mann_whitney_u(a, b);
  return c;
}

std::vector<double> moving_average(const std::vector<double>& x, size_t w) {
  std::vector<double> out(x.size());
  double sum = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    sum += x[i];
    if (i >= w) sum -= x[i - w];
    out[i] = sum / static_cast<double>(std::min(i + 1, w));
  }
  return out;
}

int64_t convergence_episode(const std::vector<double>& rewards) {
  const auto ma = moving_average(rewards, 20);
  if (ma.empty()) return 0;
  const double final = ma.back();
  size_t k = ma.size();
  while (k > 0 && std::abs(ma[k - 1] - final) <= 0.05 * std::abs(final)) --k;
  return static_cast<int64_t>(k + 1);
}

Interval bootstrap_mean_ci95(const std::vector<double>& x, int64_t resamples, Rng& rng) {
  if (x.empty() || resamples <= 0) throw std::invalid_argument("bootstrap of an empty sample");
  std::vector<double> means(static_cast<size_t>(resamples));
  for (auto& m : means) {
    double sum = 0;
    for (size_t k = 0; k < x.size(); ++k)
      sum += x[static_cast<size_t>(rng.uniform() * static_cast<double>(x.size()))];
    m = sum / static_cast<double>(x.size());
  }
  std::sort(means.begin(), means.end());
  return {means[static_cast<size_t>(0.025 * (means.size() - 1))],
          means[static_cast<size_t>(0.975 * (means.size() - 1))]};
}

Interval t_mean_ci95(const std::vector<double>& x) {
  if (x.size() < 2) return {kNaN, kNaN};
  const double n = static_cast<double>(x.size());
  double mean = 0;
  for (double v : x) mean += v / n;
  const double half =
      boost::math::quantile(boost::math::students_t(n - 1), 0.975) * std::sqrt(sample_variance(x) / n);
  return {mean - half, mean + half};
}

}  // namespace exac::stats
