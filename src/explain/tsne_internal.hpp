#pragma once
// Internal to src/explain's t-SNE (tsne.cpp, tsne_affinities.cpp): the
// threads of one run and the input affinities P (eq. 27).
#include <algorithm>
#include <cstdint>
#include <vector>

#include "src/common/parallel.hpp"
#include "src/explain/analysis.hpp"

namespace exac::explain::tsne_detail {

// Up to `threads` threads for one t-SNE, kept for the whole run: every
// iteration fans out twice, and fresh threads for each of those 2000 fan-outs
// would be started and joined as many times (docs/gru_kernels.md,
// "Persistent update threads", for the same lesson in training).
struct Lanes {
  explicit Lanes(int n) : threads(std::max(1, n)) {}
  int threads;
  WorkerThreads workers;
};

// Runs f(thread, begin, end) over [0, n) on up to lanes.threads threads (thread < lanes.threads), each
// with at least `grain` items.
template <typename F>
void parallel_for(int64_t n, Lanes& lanes, F&& f, int64_t grain = 256) {
  const int threads = static_cast<int>(std::max<int64_t>(1, std::min<int64_t>(lanes.threads, n / grain)));
  if (threads <= 1) {
    f(0, int64_t{0}, n);
    return;
  }
  const int64_t chunk = (n + threads - 1) / threads;
  lanes.workers.run(threads, [&](int64_t t) {
    f(static_cast<int>(t), std::min(n, t * chunk), std::min(n, (t + 1) * chunk));
  });
}

// Symmetric joint probabilities in compressed rows (Barnes-Hut: k nearest neighbours).
struct SparseP {
  std::vector<int64_t> row;  // n + 1 offsets
  std::vector<int32_t> col;
  std::vector<double> val;
};

// P from the points' perplexity-calibrated Gaussians: over the k = 3 perplexity
// nearest neighbours of each point (Barnes-Hut), or over every pair (exact).
SparseP sparse_affinities(const Matrix& x, double perplexity, Lanes& lanes);
Matrix dense_affinities(const Matrix& x, double perplexity, Lanes& lanes);

}  // namespace exac::explain::tsne_detail
