// PCA, t-SNE, k-means and cluster statistics on cases with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "src/common/rng.hpp"
#include "src/explain/analysis.hpp"

namespace exac::explain {
namespace {

// n points per blob around k well-separated centres in d dimensions; labels out.
Matrix blobs(int k, int n, int d, double spread, uint64_t seed, std::vector<int>* labels = nullptr) {
  Rng rng(seed);
  Matrix x(k * n, d);
  for (int c = 0; c < k; ++c)
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < d; ++j) x(c * n + i, j) = (j == c % d ? 10.0 * (c + 1) : 0.0) + spread * rng.normal();
      if (labels) labels->push_back(c);
    }
  return x;
}

// Do two labelings describe the same partition?
bool same_partition(const std::vector<int>& a, const std::vector<int>& b) {
  std::set<std::pair<int, int>> pairs;
  for (size_t i = 0; i < a.size(); ++i) pairs.insert({a[i], b[i]});
  std::set<int> la(a.begin(), a.end()), lb(b.begin(), b.end());
  return pairs.size() == la.size() && la.size() == lb.size();
}

TEST(Pca, HandComputedCase) {
  // Variance 8/3 along x, 2/3 along y (sample variance), no covariance.
  Matrix x(4, 2);
  x << 2, 0, 0, 1, -2, 0, 0, -1;
  x.rowwise() += Eigen::RowVector2d(1.0, 5.0);  // the mean is taken out
  const Pca p = pca(x, 0, false);
  ASSERT_EQ(p.explained_variance.size(), 2u);
  EXPECT_NEAR(p.explained_variance[0], 8.0 / 3.0, 1e-12);
  EXPECT_NEAR(p.explained_variance[1], 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(p.explained_variance_ratio[0], 0.8, 1e-12);
  EXPECT_NEAR(p.components(0, 0), 1.0, 1e-12);
  EXPECT_NEAR(p.components(0, 1), 0.0, 1e-12);
  EXPECT_NEAR(std::abs(p.components(1, 1)), 1.0, 1e-12);
  EXPECT_NEAR(p.projections(0, 0), 2.0, 1e-12);
  EXPECT_NEAR(p.projections(2, 0), -2.0, 1e-12);
  EXPECT_NEAR(p.mean[1], 5.0, 1e-12);
}

TEST(Pca, StandardizedIsTheCorrelationMatrix) {
  // y = 100 x exactly: one component carries everything, with equal loadings once standardised.
  Matrix x(5, 2);
  for (int i = 0; i < 5; ++i) x.row(i) << i, 100.0 * i;
  const Pca p = pca(x, 1, true);
  EXPECT_NEAR(p.explained_variance_ratio[0], 1.0, 1e-12);
  EXPECT_NEAR(p.components(0, 0), std::sqrt(0.5), 1e-9);
  EXPECT_NEAR(p.components(0, 1), std::sqrt(0.5), 1e-9);
  EXPECT_THROW(pca(Matrix(1, 2), 1, false), std::invalid_argument);
}

TEST(KMeans, RecoversSeparableBlobs) {
  std::vector<int> truth;
  const Matrix x = blobs(3, 50, 4, 0.5, 1, &truth);
  const KMeans km = kmeans(x, 3, 7);
  EXPECT_TRUE(same_partition(km.labels, truth));
  EXPECT_EQ(km.centers.rows(), 3);
  const auto stats = cluster_stats(x, km.labels, 3);
  for (const auto& s : stats) {
    EXPECT_EQ(s.size, 50);
    for (double sd : s.std) EXPECT_LT(sd, 1.0);
  }
  EXPECT_THROW(kmeans(x, 0, 1), std::invalid_argument);
  EXPECT_THROW(kmeans(x, 151, 1), std::invalid_argument);
}

TEST(KMeans, IsDeterministicAndNumbersClustersBySize) {
  std::vector<int> truth;
  Matrix x(0, 2);
  Matrix a = blobs(2, 30, 2, 0.3, 3);
  Matrix b = blobs(1, 60, 2, 0.3, 4);
  x.resize(120, 2);
  x << a, b.array() + 100.0;
  const KMeans k1 = kmeans(x, 3, 11), k2 = kmeans(x, 3, 11);
  EXPECT_EQ(k1.labels, k2.labels);
  EXPECT_EQ(k1.labels[100], 0);  // the 60-point blob is the largest
}

TEST(Tsne, ExactKeepsBlobsApartAndItsKlDecreases) {
  std::vector<int> truth;
  const Matrix x = blobs(3, 60, 10, 1.0, 2, &truth);
  TsneOptions o;
  o.perplexity = 20;
  const Tsne t = tsne(x, o);
  EXPECT_EQ(t.method, "exact");
  ASSERT_EQ(t.embedding.rows(), 180);
  EXPECT_GE(trustworthiness(x, t.embedding, 5), 0.9);
  EXPECT_TRUE(same_partition(kmeans(t.embedding, 3, 1).labels, truth));
  // After the early exaggeration the KL only goes down (allowing for rounding).
  double last = 1e300;
  for (const auto& [it, kl] : t.kl_history) {
    if (it <= o.exaggeration_iterations) continue;
    EXPECT_LE(kl, last * (1 + 1e-6)) << "iteration " << it;
    last = kl;
  }
  EXPECT_GT(t.kl, 0.0);
  EXPECT_EQ(t.kl, t.kl_history.back().second);
}

TEST(Tsne, BarnesHutAgreesWithExact) {
  std::vector<int> truth;
  const Matrix x = blobs(4, 75, 8, 1.5, 5, &truth);
  TsneOptions o;
  o.method = "exact";
  const Tsne exact = tsne(x, o);
  o.method = "barnes_hut";
  const Tsne bh = tsne(x, o);
  EXPECT_EQ(bh.method, "barnes_hut");
  // KL over k nearest neighbours (BH) and over all pairs (exact) differ a little by construction.
  EXPECT_NEAR(bh.kl, exact.kl, 0.15 * exact.kl);
  EXPECT_GE(trustworthiness(x, bh.embedding, 5), 0.9);
  EXPECT_NEAR(trustworthiness(x, bh.embedding, 5), trustworthiness(x, exact.embedding, 5), 0.03);
  EXPECT_TRUE(same_partition(kmeans(bh.embedding, 4, 1).labels, truth));
  // theta = 0 is exact forces.
  o.theta = 0.0;
  o.iterations = 300;
  const Tsne bh0 = tsne(x, o);
  EXPECT_GE(trustworthiness(x, bh0.embedding, 5), 0.9);
}

TEST(Tsne, HandlesDuplicatesAndRejectsBadOptions) {
  Matrix x = blobs(2, 150, 3, 0.5, 9);
  x.bottomRows(20).rowwise() = x.row(0);  // 20 copies of one point
  TsneOptions o;
  o.method = "barnes_hut";
  o.iterations = 300;
  const Tsne t = tsne(x, o);
  EXPECT_TRUE(t.embedding.allFinite());
  o.perplexity = 299;
  EXPECT_THROW(tsne(x, o), std::invalid_argument);
  o.perplexity = 30;
  o.method = "fast";
  EXPECT_THROW(tsne(x, o), std::invalid_argument);
}

TEST(Trustworthiness, IsOneForTheIdentityAndLowerForNoise) {
  const Matrix x = blobs(2, 40, 2, 1.0, 4);
  EXPECT_NEAR(trustworthiness(x, x, 5), 1.0, 1e-12);
  const Matrix noise = blobs(1, 80, 2, 1.0, 99);
  EXPECT_LT(trustworthiness(x, noise, 5), 0.8);
}

}  // namespace
}  // namespace exac::explain

namespace exac::explain {
namespace {

TEST(Spearman, RanksWithTiesAndRefusesConstants) {
  EXPECT_NEAR(spearman({1, 2, 3, 4}, {10, 20, 30, 40}), 1.0, 1e-12);
  EXPECT_NEAR(spearman({1, 2, 3, 4}, {4, 3, 2, 1}), -1.0, 1e-12);
  EXPECT_NEAR(spearman({1, 2, 3}, {1, 8, 27}), 1.0, 1e-12);  // monotone, not linear
  // Ties take their average rank: ranks (0, 1.5, 1.5, 3) against (0, 1, 2, 3).
  EXPECT_NEAR(spearman({1, 2, 2, 3}, {1, 2, 3, 4}), 0.9486832980505138, 1e-12);
  EXPECT_TRUE(std::isnan(spearman({1, 1, 1}, {1, 2, 3})));
  EXPECT_TRUE(std::isnan(spearman({1}, {2})));
  EXPECT_THROW(spearman({1, 2}, {1, 2, 3}), std::invalid_argument);
}

TEST(RankCorrelation, CountsRealEntriesAndSkipsConstantRows) {
  // 3 rows, T = 2, F = 2; row 0's first step is padding.
  const std::vector<float> a = {9, 9, 1, 2, /**/ 1, 2, 3, 4, /**/ 0, 0, 0, 0};
  const std::vector<float> b = {-5, 7, -3, 4, /**/ 4, 3, 2, 1, /**/ 1, 2, 3, 4};
  const std::vector<float> masks = {0, 1, 1, 1, 1, 1};
  int64_t counted = 0;
  // Row 0: |(1, 2)| against |(-3, 4)|: rho 1; row 1: -1; row 2: constant, skipped.
  EXPECT_NEAR(mean_rank_correlation(a, b, masks, 3, 2, 2, &counted), 0.0, 1e-12);
  EXPECT_EQ(counted, 2);
  EXPECT_NEAR(mean_rank_correlation(a, a, masks, 2, 2, 2), 1.0, 1e-12);
}

// A recording-like case: 10 episodes of a "masked" variable v (a random walk
// per episode) and 16 hidden units; unit 3 is 2 v + 1 by construction.
struct Synthetic {
  Matrix hidden, noise;
  Matrix v;
  std::vector<int64_t> episode;
};
Synthetic synthetic() {
  Rng rng(7);
  const int episodes = 10, steps = 80, units = 16;
  Synthetic s{Matrix(episodes * steps, units), Matrix(episodes * steps, units), Matrix(episodes * steps, 1), {}};
  for (int e = 0; e < episodes; ++e) {
    double v = rng.normal();
    for (int t = 0; t < steps; ++t) {
      const int i = e * steps + t;
      v += 0.1 * rng.normal();
      s.v(i, 0) = v;
      for (int u = 0; u < units; ++u) s.hidden(i, u) = rng.normal(), s.noise(i, u) = rng.normal();
      s.hidden(i, 3) = 2 * v + 1;
      s.episode.push_back(e);
    }
  }
  return s;
}

TEST(RidgeProbe, ReconstructsALinearlyEncodedVariableAndNotNoise) {
  const Synthetic s = synthetic();
  const auto encoded = ridge_probes(s.hidden, s.v, s.episode);
  ASSERT_EQ(encoded.size(), 1u);
  EXPECT_GT(encoded[0].r2, 0.999);
  EXPECT_EQ(encoded[0].train_rows + encoded[0].test_rows, 800);
  EXPECT_EQ(encoded[0].train_rows, 400);  // alternate episodes
  // Noise explains nothing of held-out episodes; a little below 0, since each
  // held-out episode's level differs from the training mean the probe predicts.
  const auto noise = ridge_probes(s.noise, s.v, s.episode);
  EXPECT_LT(noise[0].r2, 0.05);
  EXPECT_GT(noise[0].r2, -0.3);
}

TEST(RidgeProbe, SaysWhyItCannotScore) {
  Synthetic s = synthetic();
  const std::vector<int64_t> one(s.episode.size(), 0);
  const auto single = ridge_probes(s.hidden, s.v, one);
  EXPECT_TRUE(std::isnan(single[0].r2));
  EXPECT_EQ(single[0].note, "needs at least 2 episodes");
  const Matrix constant = Matrix::Constant(s.v.rows(), 1, 0.5);
  const auto flat = ridge_probes(s.hidden, constant, s.episode);
  EXPECT_TRUE(std::isnan(flat[0].r2));
  EXPECT_EQ(flat[0].note, "constant in the held-out episodes");
  EXPECT_THROW(ridge_probes(s.hidden, s.v.topRows(10), s.episode), std::invalid_argument);
}

}  // namespace
}  // namespace exac::explain
