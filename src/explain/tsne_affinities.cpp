// t-SNE's input affinities (src/explain/tsne_internal.hpp), as scikit-learn
// computes them.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "src/explain/tsne_internal.hpp"

namespace exac::explain::tsne_detail {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// Conditional P_{j|i} for one point from squared distances to its candidates:
// the Gaussian precision is found by bisection so that the perplexity matches
// (as scikit-learn's _binary_search_perplexity).
void conditional_row(const double* d, int64_t m, double perplexity, double* p) {
  const double target = std::log(perplexity);
  double beta = 1.0, lo = -std::numeric_limits<double>::infinity(),
         hi = std::numeric_limits<double>::infinity();
  for (int step = 0; step < 100; ++step) {
    double sum = 0.0;
    for (int64_t j = 0; j < m; ++j) sum += p[j] = std::exp(-d[j] * beta);
    if (sum == 0.0) sum = 1e-8;
    double sum_dp = 0.0;
    for (int64_t j = 0; j < m; ++j) {
      p[j] /= sum;
      sum_dp += d[j] * p[j];
    }
    const double entropy = std::log(sum) + beta * sum_dp;
    const double diff = entropy - target;
    if (std::abs(diff) <= 1e-5) break;
    if (diff > 0) {
      lo = beta;
      beta = hi == std::numeric_limits<double>::infinity() ? beta * 2.0 : (beta + hi) / 2.0;
    } else {
      hi = beta;
      beta = lo == -std::numeric_limits<double>::infinity() ? beta / 2.0 : (beta + lo) / 2.0;
    }
  }
}

}  // namespace

SparseP sparse_affinities(const Matrix& x, double perplexity, Lanes& lanes) {
  const int64_t n = x.rows();
  const int64_t k = std::min<int64_t>(n - 1, static_cast<int64_t>(3.0 * perplexity + 1.0));
  std::vector<int32_t> nn(n * k);
  std::vector<double> cond(n * k);
  const Eigen::VectorXd norms = x.rowwise().squaredNorm();
  parallel_for(n, lanes, [&](int, int64_t begin, int64_t end) {
    // Squared distances of kBlock rows at a time into one buffer per thread: a fresh 20 MB matrix per
    // block went to the kernel for pages every time.
    constexpr int64_t kBlock = 64;
    Matrix d(kBlock, n);
    std::vector<int32_t> order(n);
    std::vector<double> dk(k);
    for (int64_t b = begin; b < end; b += kBlock) {
      const int64_t e = std::min(end, b + kBlock);
      squared_distances(x, norms, b, e, d);
      for (int64_t i = b; i < e; ++i) {
        const double* di = d.row(i - b).data();
        std::iota(order.begin(), order.end(), 0);
        order.erase(order.begin() + i);  // not itself
        std::nth_element(order.begin(), order.begin() + (k - 1), order.end(),
                         [di](int32_t a, int32_t c) { return di[a] < di[c] || (di[a] == di[c] && a < c); });
        std::sort(order.begin(), order.begin() + k,
                  [di](int32_t a, int32_t c) { return di[a] < di[c] || (di[a] == di[c] && a < c); });
        for (int64_t j = 0; j < k; ++j) {
          nn[i * k + j] = order[j];
          dk[j] = di[order[j]];
        }
        conditional_row(dk.data(), k, perplexity, cond.data() + i * k);
        order.resize(n);
      }
    }
  });
  // P = (P + P^T) / sum, merged per row.
  std::vector<std::vector<std::pair<int32_t, double>>> rows(n);
  for (int64_t i = 0; i < n; ++i)
    for (int64_t j = 0; j < k; ++j) {
      rows[i].push_back({nn[i * k + j], cond[i * k + j]});
      rows[nn[i * k + j]].push_back({static_cast<int32_t>(i), cond[i * k + j]});
    }
  SparseP p;
  p.row.assign(n + 1, 0);
  double total = 0.0;
  for (int64_t i = 0; i < n; ++i) {
    auto& r = rows[i];
    std::sort(r.begin(), r.end());
    for (size_t a = 0; a < r.size();) {
      size_t b = a;
      double v = 0.0;
      while (b < r.size() && r[b].first == r[a].first) v += r[b++].second;
      p.col.push_back(r[a].first);
      p.val.push_back(v);
      total += v;
      a = b;
    }
    p.row[i + 1] = static_cast<int64_t>(p.col.size());
  }
  total = std::max(total, kEps);
  for (double& v : p.val) v /= total;
  return p;
}

Matrix dense_affinities(const Matrix& x, double perplexity, Lanes& lanes) {
  const int64_t n = x.rows();
  const Matrix d = squared_distances(x, 0, n);
  Matrix cond = Matrix::Zero(n, n);
  parallel_for(n, lanes, [&](int, int64_t begin, int64_t end) {
    std::vector<double> di(n - 1), pi(n - 1);
    for (int64_t i = begin; i < end; ++i) {
      for (int64_t j = 0, c = 0; j < n; ++j)
        if (j != i) di[c++] = d(i, j);
      conditional_row(di.data(), n - 1, perplexity, pi.data());
      for (int64_t j = 0, c = 0; j < n; ++j)
        if (j != i) cond(i, j) = pi[c++];
    }
  });
  Matrix p = cond + cond.transpose();
  p /= std::max(p.sum(), kEps);
  return p.cwiseMax(kEps);
}

}  // namespace exac::explain::tsne_detail
