#include "src/explain/analysis.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "src/common/rng.hpp"
#include "src/common/parallel.hpp"

namespace exac::explain {
namespace {
constexpr double kEps = std::numeric_limits<double>::epsilon();
}  // namespace

void squared_distances(const Matrix& x, const Eigen::VectorXd& norms, int64_t begin, int64_t end, Matrix& out) {
  auto d = out.topRows(end - begin);
  d.noalias() = -2.0 * x.middleRows(begin, end - begin) * x.transpose();
  d.rowwise() += norms.transpose();
  d.colwise() += norms.segment(begin, end - begin);
  d = d.cwiseMax(0.0);
}

Matrix squared_distances(const Matrix& x, int64_t begin, int64_t end) {
  Matrix d(end - begin, x.rows());
  squared_distances(x, x.rowwise().squaredNorm(), begin, end, d);
  return d;
}

Pca pca(const Matrix& x, int components, bool standardize) {
  const int64_t n = x.rows(), d = x.cols();
  if (n < 2) throw std::invalid_argument("PCA needs at least 2 samples, got " + std::to_string(n));
  if (components <= 0 || components > d) components = static_cast<int>(d);
  Pca out;
  const Eigen::RowVectorXd mean = x.colwise().mean();
  Matrix c = x.rowwise() - mean;
  Eigen::RowVectorXd scale = Eigen::RowVectorXd::Ones(d);
  if (standardize) {
    scale = (c.colwise().squaredNorm() / static_cast<double>(n - 1)).cwiseSqrt();
    for (int64_t j = 0; j < d; ++j)
      if (!(scale(j) > 1e-12)) scale(j) = 1.0;  // a constant variable stays 0
    c = c.array().rowwise() / scale.array();
  }
  const Matrix cov = (c.transpose() * c) / static_cast<double>(n - 1);
  Eigen::SelfAdjointEigenSolver<Matrix> eig(cov);
  const Eigen::VectorXd values = eig.eigenvalues().reverse().cwiseMax(0.0);
  Matrix vectors = eig.eigenvectors().rowwise().reverse().transpose();  // rows: axes, descending
  const double total = std::max(values.sum(), kEps);
  out.mean.assign(mean.data(), mean.data() + d);
  out.scale.assign(scale.data(), scale.data() + d);
  out.components.resize(components, d);
  for (int a = 0; a < components; ++a) {
    Eigen::Index big = 0;
    vectors.row(a).cwiseAbs().maxCoeff(&big);
    if (vectors(a, big) < 0) vectors.row(a) *= -1.0;
    out.components.row(a) = vectors.row(a);
    out.explained_variance.push_back(values(a));
    out.explained_variance_ratio.push_back(values(a) / total);
  }
  out.projections = c * out.components.transpose();
  return out;
}

namespace {
// k-means++ seeding (Arthur and Vassilvitskii 2007): each next centre is a
// point drawn with probability proportional to its squared distance to the
// nearest centre so far. dist: [n] scratch, left holding those distances.
Matrix kmeans_plus_plus(const Matrix& x, int k, Rng& rng, std::vector<double>& dist) {
  const int64_t n = x.rows();
  Matrix centers(k, x.cols());
  centers.row(0) = x.row(static_cast<int64_t>(rng.uniform() * static_cast<double>(n)) % n);
  for (int64_t i = 0; i < n; ++i) dist[i] = (x.row(i) - centers.row(0)).squaredNorm();
  for (int c = 1; c < k; ++c) {
    const double total = std::accumulate(dist.begin(), dist.end(), 0.0);
    double u = rng.uniform() * total;
    int64_t pick = n - 1;
    for (int64_t i = 0; i < n; ++i) {
      u -= dist[i];
      if (u < 0) {
        pick = i;
        break;
      }
    }
    centers.row(c) = x.row(pick);
    for (int64_t i = 0; i < n; ++i) dist[i] = std::min(dist[i], (x.row(i) - centers.row(c)).squaredNorm());
  }
  return centers;
}
}  // namespace

KMeans kmeans(const Matrix& x, int k, uint64_t seed, int n_init, int max_iterations) {
  const int64_t n = x.rows(), d = x.cols();
  if (k < 1 || k > n)
    throw std::invalid_argument("k-means needs 1 <= k <= n = " + std::to_string(n) +
                                ", got k = " + std::to_string(k));
  Rng rng(seed);
  KMeans best;
  best.inertia = std::numeric_limits<double>::infinity();
  std::vector<double> dist(n);
  for (int run = 0; run < std::max(1, n_init); ++run) {
    Matrix centers = kmeans_plus_plus(x, k, rng, dist);
    // Lloyd's iterations.
    std::vector<int> labels(n, -1);
    int iterations = 0;
    double inertia = 0.0;
    for (; iterations < max_iterations; ++iterations) {
      bool changed = false;
      inertia = 0.0;
      for (int64_t i = 0; i < n; ++i) {
        int arg = 0;
        double bestd = std::numeric_limits<double>::infinity();
        for (int c = 0; c < k; ++c) {
          const double dd = (x.row(i) - centers.row(c)).squaredNorm();
          if (dd < bestd) {
            bestd = dd;
            arg = c;
          }
        }
        dist[i] = bestd;
        inertia += bestd;
        if (labels[i] != arg) {
          labels[i] = arg;
          changed = true;
        }
      }
      if (!changed) break;
      Matrix sums = Matrix::Zero(k, d);
      std::vector<int64_t> counts(k, 0);
      for (int64_t i = 0; i < n; ++i) {
        sums.row(labels[i]) += x.row(i);
        ++counts[labels[i]];
      }
      for (int c = 0; c < k; ++c) {
        if (counts[c] > 0) {
          centers.row(c) = sums.row(c) / static_cast<double>(counts[c]);
        } else {  // an empty cluster takes the point farthest from its centre
          const int64_t far = std::max_element(dist.begin(), dist.end()) - dist.begin();
          centers.row(c) = x.row(far);
          dist[far] = 0.0;
        }
      }
    }
    if (inertia < best.inertia) {
      best.inertia = inertia;
      best.labels = labels;
      best.centers = centers;
      best.iterations = iterations;
    }
  }
  // Clusters numbered by size, largest first, so that results read the same across runs.
  std::vector<int64_t> size(k, 0);
  for (int l : best.labels) ++size[l];
  std::vector<int> order(k);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return size[a] > size[b]; });
  std::vector<int> rank(k);
  Matrix centers(k, d);
  for (int r = 0; r < k; ++r) {
    rank[order[r]] = r;
    centers.row(r) = best.centers.row(order[r]);
  }
  for (int& l : best.labels) l = rank[l];
  best.centers = centers;
  return best;
}

std::vector<ClusterStats> cluster_stats(const Matrix& values, const std::vector<int>& labels, int k) {
  const int64_t d = values.cols();
  std::vector<ClusterStats> out(k);
  for (int c = 0; c < k; ++c) {
    out[c].cluster = c;
    out[c].mean.assign(d, 0.0);
    out[c].std.assign(d, 0.0);
  }
  for (int64_t i = 0; i < values.rows(); ++i) {
    auto& s = out[labels[i]];
    ++s.size;
    for (int64_t j = 0; j < d; ++j) s.mean[j] += values(i, j);
  }
  for (auto& s : out)
    for (double& m : s.mean) m /= std::max<int64_t>(1, s.size);
  for (int64_t i = 0; i < values.rows(); ++i) {
    auto& s = out[labels[i]];
    for (int64_t j = 0; j < d; ++j) s.std[j] += (values(i, j) - s.mean[j]) * (values(i, j) - s.mean[j]);
  }
  for (auto& s : out)
    for (double& v : s.std) v = std::sqrt(v / static_cast<double>(std::max<int64_t>(1, s.size)));
  return out;
}

double trustworthiness(const Matrix& x, const Matrix& y, int k) {
  const int64_t n = x.rows();
  if (k < 1 || 2 * k >= n) throw std::invalid_argument("trustworthiness needs 1 <= k < n / 2");
  const Matrix dx = squared_distances(x, 0, n), dy = squared_distances(y, 0, n);
  double penalty = 0.0;
  std::vector<int64_t> order(n), rank(n);
  for (int64_t i = 0; i < n; ++i) {
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
      if (a == i || b == i) return a == i && b != i;  // itself first (rank 0)
      return dx(i, a) < dx(i, b) || (dx(i, a) == dx(i, b) && a < b);
    });
    for (int64_t r = 0; r < n; ++r) rank[order[r]] = r;
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
      if (a == i || b == i) return a == i && b != i;
      return dy(i, a) < dy(i, b) || (dy(i, a) == dy(i, b) && a < b);
    });
    for (int64_t r = 1; r <= k; ++r) penalty += std::max<int64_t>(0, rank[order[r]] - k);
  }
  const double kk = k, nn = static_cast<double>(n);
  return 1.0 - penalty * (2.0 / (nn * kk * (2.0 * nn - 3.0 * kk - 1.0)));
}

}  // namespace exac::explain
