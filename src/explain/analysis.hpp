#pragma once
// Analyses of recorded states and hidden states (Eigen, no LibTorch): PCA
// (eq. 26), t-SNE (eq. 27, exact and Barnes-Hut), k-means++ and per-cluster
// statistics (the paper's tables 6-9), trustworthiness of an embedding.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace exac::explain {

// Rows are samples, columns variables (row-major, as LibTorch's [N, F]).
using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Squared Euclidean distances of rows [begin, end) of x to every row: [end - begin, n].
Matrix squared_distances(const Matrix& x, int64_t begin, int64_t end);
// The same into out's first end - begin rows (out: [>= end - begin, n]), with norms = each row's
// squared norm: callers that compute many blocks keep one buffer (no fresh pages per block).
void squared_distances(const Matrix& x, const Eigen::VectorXd& norms, int64_t begin, int64_t end, Matrix& out);

// A copy of row-major float data [rows, cols] (a contiguous LibTorch tensor's layout).
inline Matrix from_rows(const float* data, int64_t rows, int64_t cols) {
  using FloatRows = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  return Eigen::Map<const FloatRows>(data, rows, cols).cast<double>();
}

struct Pca {
  std::vector<double> mean;                      // per variable
  std::vector<double> scale;                     // per variable: its std if standardised, else 1
  std::vector<double> explained_variance;        // per component, descending
  std::vector<double> explained_variance_ratio;  // of the total variance
  Matrix components;                             // [k, d]: row c is axis c's loadings per variable
  Matrix projections;                            // [n, k]
};

// components <= d (0: all). standardize: PCA of z-scores (correlation
// matrix), so that variables in different units compare. Sample variance
// (n - 1), as scikit-learn. The sign of each axis is fixed so that its
// largest loading is positive. Throws std::invalid_argument for n < 2.
Pca pca(const Matrix& x, int components, bool standardize);

struct TsneOptions {
  double perplexity = 30.0;
  int iterations = 1000;
  std::string method = "auto";  // exact | barnes_hut | auto (exact up to exact_max points)
  // Exact t-SNE costs O(n^2) per iteration. Whole explain runs of the shipped
  // model4, medians of 3 alternating rounds (tools/bench_tsne_method.sh,
  // 2026-12-17 08:47, 2 cores): 1500 steps 11.14 s exact against 5.59 s
  // Barnes-Hut, 1000 steps 5.88 against 4.15, 500 steps 4.08 against 3.32.
  // Up to 500 steps exact keeps its exact gradients for under a second more.
  int exact_max = 500;
  double theta = 0.5;  // Barnes-Hut accuracy (0: exact forces)
  double early_exaggeration = 12.0;
  int exaggeration_iterations = 250;
  double learning_rate = 0.0;  // 0: max(n / early_exaggeration / 4, 50), as scikit-learn's "auto"
  uint64_t seed = 0;           // only breaks ties: the PCA initialisation is deterministic
  int threads = 2;
};

struct Tsne {
  Matrix embedding;  // [n, 2]
  double kl = 0.0;   // final KL(P || Q)
  std::string method;
  int iterations = 0;
  double perplexity = 0.0;  // the one used
  std::vector<std::pair<int, double>> kl_history;  // (iteration, KL) every 50 iterations
};

// Perplexity must be in (0, n - 1). Throws std::invalid_argument.
Tsne tsne(const Matrix& x, const TsneOptions& options = {});
// The method tsne() runs for n points: "exact" or "barnes_hut" (auto: exact up to exact_max).
std::string tsne_method(int64_t n, const TsneOptions& options);

struct KMeans {
  std::vector<int> labels;  // per row, 0..k-1, ordered by cluster size (0 largest)
  Matrix centers;           // [k, d]
  double inertia = 0.0;     // sum of squared distances to the centres
  int iterations = 0;
};

// k-means++ seeding, Lloyd's iterations, best of n_init runs. Throws
// std::invalid_argument for k < 1 or k > n.
KMeans kmeans(const Matrix& x, int k, uint64_t seed, int n_init = 10, int max_iterations = 300);

struct ClusterStats {
  int cluster = 0;
  int64_t size = 0;
  std::vector<double> mean, std;  // per variable (population std)
};
std::vector<ClusterStats> cluster_stats(const Matrix& values, const std::vector<int>& labels, int k);

// Spearman's rank correlation (average ranks for ties); NaN when either is
// constant or they have fewer than 2 values. Throws std::invalid_argument for
// different sizes.
double spearman(const std::vector<double>& a, const std::vector<double>& b);

// Mean over rows of Spearman's rank correlation between |a| and |b| over the
// row's real window entries (mask 1, every variable); rows where either map is
// constant are skipped (counted: the rows that were not); NaN when every row
// is. a, b: [rows, T, F]; masks: [rows, T].
double mean_rank_correlation(const std::vector<float>& a, const std::vector<float>& b,
                             const std::vector<float>& masks, int64_t rows, int64_t window, int64_t features,
                             int64_t* counted = nullptr);

// Linear probes (ridge regression) of each column of y from the rows of x, fitted on half
// of the episodes and scored on the other half (docs/explanation_checks.md).
struct Probe {
  double r2 = 0.0;      // on the held-out episodes (1 - SS_res / SS_tot; may be negative); NaN: no score
  double lambda = 0.0;  // the ridge penalty chosen, relative to the training rows
  int64_t train_rows = 0, test_rows = 0;
  std::string note;  // why r2 is NaN, when it is
};
// episode[i]: row i's episode. Episodes in order of their ids alternate
// between training and testing; within the training half they alternate again
// between fitting and validating the penalty (from 1e-6 to 10 times the
// training rows, on standardised columns), then the probe is refitted on the
// whole training half. Needs 2 episodes (4 to choose the penalty; with fewer
// it is 1e-3) and a column that varies in the test half. One Probe per column.
// Throws std::invalid_argument when x, y and episode differ in rows.
std::vector<Probe> ridge_probes(const Matrix& x, const Matrix& y, const std::vector<int64_t>& episode);

// Trustworthiness (Venna and Kaski; as scikit-learn) of embedding y of x
// with k neighbours: 1 when y's neighbourhoods hold no intruders.
double trustworthiness(const Matrix& x, const Matrix& y, int k);

}  // namespace exac::explain
