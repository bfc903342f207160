// PCA, t-SNE, k-means and cluster statistics on cases with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "envs/rng.hpp"
#include "src/explain/analysis.hpp"

namespace exac::explain {
namespace {

// n points per blob around k well-separated centres in d dimensions; labels out.
Matrix blobs(int k, int n, int d, double spread, uint64_t seed, std::vector<int>* labels = nullptr) {
  envs::Rng rng(seed);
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
