// Rank correlation and linear probes for the explanation checks
// (docs/explanation_checks.md). Eigen, no LibTorch.
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "src/explain/analysis.hpp"

namespace exac::explain {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<double> ranks(const std::vector<double>& v) {
  std::vector<size_t> order(v.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (size_t i = 0; i < order.size();) {
    size_t j = i;
    while (j + 1 < order.size() && v[order[j + 1]] == v[order[i]]) ++j;
    const double mean_rank = 0.5 * static_cast<double>(i + j);
    for (size_t k = i; k <= j; ++k) r[order[k]] = mean_rank;
    i = j + 1;
  }
  return r;
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / n, mb = std::accumulate(b.begin(), b.end(), 0.0) / n;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : kNaN;
}

// Ridge regressions of every column of y on the standardised columns of x,
// from one set of rows: the Gram matrix is shared by every column and penalty.
class Ridge {
 public:
  Ridge(const Matrix& x, const Matrix& y, const std::vector<int64_t>& rows) {
    const int64_t n = static_cast<int64_t>(rows.size()), d = x.cols();
    n_ = static_cast<double>(n);
    Matrix z(n, d), t(n, y.cols());
    for (int64_t i = 0; i < n; ++i) z.row(i) = x.row(rows[i]), t.row(i) = y.row(rows[i]);
    mean_ = z.colwise().mean();
    z.rowwise() -= mean_;
    scale_ = (z.colwise().squaredNorm() / std::max<double>(n_ - 1, 1)).cwiseSqrt();
    for (int64_t j = 0; j < d; ++j) scale_(j) = scale_(j) > 1e-12 ? 1.0 / scale_(j) : 0.0;  // constant: unused
    z = z.array().rowwise() * scale_.array();
    intercept_ = t.colwise().mean();
    t.rowwise() -= intercept_;
    gram_ = z.transpose() * z;
    zty_ = z.transpose() * t;
  }
  // Weights [d, m] for penalty lambda (relative to the rows).
  Eigen::MatrixXd weights(double lambda) const {
    Eigen::MatrixXd g = gram_;
    g.diagonal().array() += lambda * n_;
    return g.ldlt().solve(zty_);
  }
  // R^2 of each column on `rows` (NaN for a column constant there).
  Eigen::VectorXd r2(const Eigen::MatrixXd& w, const Matrix& x, const Matrix& y,
                     const std::vector<int64_t>& rows) const {
    const int64_t n = static_cast<int64_t>(rows.size()), m = y.cols();
    Matrix z(n, x.cols()), t(n, m);
    for (int64_t i = 0; i < n; ++i) z.row(i) = x.row(rows[i]), t.row(i) = y.row(rows[i]);
    z.rowwise() -= mean_;
    z = z.array().rowwise() * scale_.array();
    Matrix pred = z * w;
    pred.rowwise() += intercept_;
    Eigen::VectorXd out(m);
    for (int64_t c = 0; c < m; ++c) {
      const double tot = (t.col(c).array() - t.col(c).mean()).square().sum();
      const double res = (t.col(c) - pred.col(c)).squaredNorm();
      out(c) = tot > 1e-12 * static_cast<double>(n) ? 1.0 - res / tot : kNaN;
    }
    return out;
  }

 private:
  double n_ = 0;
  Eigen::RowVectorXd mean_, scale_, intercept_;
  Eigen::MatrixXd gram_, zty_;
};

// Rows of the episodes at even (part 0) or odd (part 1) positions of `ids`.
std::vector<int64_t> rows_of(const std::vector<int64_t>& episode, const std::vector<int64_t>& ids, int part,
                             const std::vector<int64_t>& among) {
  std::vector<int64_t> out;
  for (int64_t i : among) {
    const auto pos = std::lower_bound(ids.begin(), ids.end(), episode[i]) - ids.begin();
    if (pos % 2 == part) out.push_back(i);
  }
  return out;
}

std::vector<int64_t> episode_ids(const std::vector<int64_t>& episode, const std::vector<int64_t>& rows) {
  std::vector<int64_t> ids;
  for (int64_t i : rows) ids.push_back(episode[i]);
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  return ids;
}

}  // namespace

double spearman(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size())
    throw std::invalid_argument("spearman: " + std::to_string(a.size()) + " against " + std::to_string(b.size()) +
                                " values");
  if (a.size() < 2) return kNaN;
  return pearson(ranks(a), ranks(b));
}

double mean_rank_correlation(const std::vector<float>& a, const std::vector<float>& b,
                             const std::vector<float>& masks, int64_t rows, int64_t window, int64_t features,
                             int64_t* counted_out) {
  double total = 0;
  int64_t counted = 0;
  std::vector<double> x, y;
  for (int64_t i = 0; i < rows; ++i) {
    x.clear();
    y.clear();
    for (int64_t t = 0; t < window; ++t) {
      if (masks[i * window + t] == 0.f) continue;
      for (int64_t f = 0; f < features; ++f) {
        const int64_t k = (i * window + t) * features + f;
        x.push_back(std::abs(a[k]));
        y.push_back(std::abs(b[k]));
      }
    }
    const double r = spearman(x, y);
    if (std::isnan(r)) continue;
    total += r;
    ++counted;
  }
  if (counted_out != nullptr) *counted_out = counted;
  return counted ? total / counted : std::numeric_limits<double>::quiet_NaN();
}

std::vector<Probe> ridge_probes(const Matrix& x, const Matrix& y, const std::vector<int64_t>& episode) {
  if (x.rows() != y.rows() || static_cast<size_t>(x.rows()) != episode.size())
    throw std::invalid_argument("ridge_probes: x, y and episode must have as many rows");
  const int64_t m = y.cols();
  std::vector<Probe> out(m);
  std::vector<int64_t> all(x.rows());
  std::iota(all.begin(), all.end(), 0);
  const auto ids = episode_ids(episode, all);
  if (ids.size() < 2) {
    for (auto& p : out) p.r2 = kNaN, p.note = "needs at least 2 episodes";
    return out;
  }
  const auto train = rows_of(episode, ids, 0, all), test = rows_of(episode, ids, 1, all);
  std::vector<double> lambda(m, 1e-3);
  const auto train_ids = episode_ids(episode, train);
  if (train_ids.size() >= 2) {
    const auto fit = rows_of(episode, train_ids, 0, train), check = rows_of(episode, train_ids, 1, train);
    const Ridge ridge(x, y, fit);
    std::vector<double> best(m, -std::numeric_limits<double>::infinity());
    for (double l = 1e-6; l <= 10.0 * (1 + 1e-9); l *= 10) {
      const Eigen::VectorXd r2 = ridge.r2(ridge.weights(l), x, y, check);
      for (int64_t c = 0; c < m; ++c)
        if (std::isfinite(r2(c)) && r2(c) > best[c]) best[c] = r2(c), lambda[c] = l;
    }
  }
  const Ridge ridge(x, y, train);
  for (int64_t c = 0; c < m; ++c) {
    const double r2 = ridge.r2(ridge.weights(lambda[c]), x, y, test)(c);
    out[c] = {r2, lambda[c], static_cast<int64_t>(train.size()), static_cast<int64_t>(test.size()),
              std::isnan(r2) ? "constant in the held-out episodes" : ""};
  }
  return out;
}

}  // namespace exac::explain
