// t-SNE (eq. 27): exact and Barnes-Hut, on scikit-learn's schedule.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "src/common/rng.hpp"
#include "src/common/parallel.hpp"
#include "src/explain/analysis.hpp"
#include "src/explain/tsne_internal.hpp"

namespace exac::explain {
namespace {

using tsne_detail::Lanes;
using tsne_detail::parallel_for;
using tsne_detail::SparseP;

constexpr double kEps = std::numeric_limits<double>::epsilon();

constexpr int kLanes = 8;  // doubles per vector operation in sum_list

// Over `count` entries (x, y, weight w), with q = 1 / (1 + |p - e|^2) for the
// point p = (px, py): sums[0..1] = sum w q^k (p - e), k = 2 for the repulsion
// (the weight: a cell's point count) and k = 1 for the attraction (the
// weight: p_ij), and sums[2] = sum w q. Entry e is (xy[2 * at(e)],
// xy[2 * at(e) + 1]) and its weight weights[e], where at is `index` or, if
// null, the identity. GCC's and Clang's vector extension: kLanes entries per
// operation, in the registers the processor has (the last block padded with
// weight 0); each lane sums apart and the lanes are added in order, so every
// clone (GCC compiles one for AVX-512, one for AVX2 and one for any x86-64,
// and picks at load time) gives the same bits: no clone fuses a multiply and
// an add (-ffp-contract=off, CMakeLists.txt).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void sum_list(const double* xy, const int32_t* index, const double* weights, int64_t count, double px, double py,
              bool squared, double sums[3]) {
  using Vec = double __attribute__((vector_size(kLanes * sizeof(double))));
  Vec sx = {}, sy = {}, sq = {};
  for (int64_t b = 0; b < count; b += kLanes) {
    Vec bx, by, bw;
    for (int l = 0; l < kLanes; ++l) {
      const int64_t e = b + l;
      const int64_t at = e < count ? (index ? index[e] : e) : -1;
      bx[l] = at >= 0 ? xy[2 * at] : px;
      by[l] = at >= 0 ? xy[2 * at + 1] : py;
      bw[l] = at >= 0 ? weights[e] : 0.0;
    }
    const Vec dx = px - bx, dy = py - by;
    const Vec q = 1.0 / (1.0 + dx * dx + dy * dy), wq = bw * q, f = squared ? wq * q : wq;
    sq += wq;
    sx += f * dx;
    sy += f * dy;
  }
  sums[0] = sums[1] = sums[2] = 0.0;
  for (int l = 0; l < kLanes; ++l) {
    sums[0] += sx[l];
    sums[1] += sy[l];
    sums[2] += sq[l];
  }
}

// A walk's interaction list for sum_list: coordinates in pairs, and weights.
struct List {
  std::vector<double> xy, weight;
  void clear() {
    xy.clear();
    weight.clear();
  }
  void add(double ex, double ey, double w) {
    xy.push_back(ex);
    xy.push_back(ey);
    weight.push_back(w);
  }
};

// A quadtree over the embedding for the Barnes-Hut repulsive forces, walked
// once per group of nearby points rather than once per point
// (docs/gru_kernels.md, "exac explain's time"). A group's walk accepts a cell
// only if the cell's side is under theta times its distance from the group's
// bounding box, which implies the per-point criterion for each of the
// group's points, and collects what it accepts into an interaction list that
// the group's points then sum without branches. The storage is kept from one
// iteration to the next.
class QuadTree {
 public:
  static constexpr int32_t kGroup = 64;  // points that share one walk (at most)

  // Rebuilds the tree over y's rows (y must outlive the next repulsion calls).
  void build(const Matrix& y) {
    y_ = &y;
    const int64_t n = y.rows();
    order_.resize(static_cast<size_t>(n));
    std::iota(order_.begin(), order_.end(), 0);
    double minx = y(0, 0), maxx = minx, miny = y(0, 1), maxy = miny;
    for (int64_t i = 1; i < n; ++i) {
      minx = std::min(minx, y(i, 0));
      maxx = std::max(maxx, y(i, 0));
      miny = std::min(miny, y(i, 1));
      maxy = std::max(maxy, y(i, 1));
    }
    const double half = std::max({maxx - minx, maxy - miny, 1e-12}) / 2.0 * (1.0 + 1e-6);
    nodes_.clear();
    groups_.clear();
    nodes_.push_back(Node{(minx + maxx) / 2, (miny + maxy) / 2, half, 0, 0, 0, static_cast<int32_t>(n)});
    split(0, 0, n + 1);
  }

  // The cells whose walks cover every point once: the largest cells of at most kGroup points.
  const std::vector<int32_t>& groups() const { return groups_; }

  // For each point i of group g: sum_j q_ij^2 (y_i - y_j) with q = 1 / (1 + d^2) into (fx[i], fy[i]),
  // and sum_j q_ij into sum_q[i] (j != i; points that coincide with i count, at distance 0).
  void repulsion(int32_t g, double theta2, List& list, double* fx, double* fy, double* sum_q) const {
    const Matrix& y = *y_;
    const Node& group = nodes_[g];
    double bx0 = y(order_[group.begin], 0), bx1 = bx0, by0 = y(order_[group.begin], 1), by1 = by0;
    for (int32_t a = group.begin + 1; a < group.end; ++a) {
      bx0 = std::min(bx0, y(order_[a], 0));
      bx1 = std::max(bx1, y(order_[a], 0));
      by0 = std::min(by0, y(order_[a], 1));
      by1 = std::max(by1, y(order_[a], 1));
    }
    list.clear();
    int32_t stack[512];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& node = nodes_[stack[--top]];
      if (node.children == 0) {
        for (int32_t a = node.begin; a < node.end; ++a) list.add(y(order_[a], 0), y(order_[a], 1), 1.0);
        continue;
      }
      const double dx = std::max({bx0 - node.mx, node.mx - bx1, 0.0});
      const double dy = std::max({by0 - node.my, node.my - by1, 0.0});
      // A cell that overlaps the group's box is opened whatever theta is, so that each point of the
      // group meets itself in the list once, as a point.
      const bool apart = node.cx + node.half < bx0 || node.cx - node.half > bx1 || node.cy + node.half < by0 ||
                         node.cy - node.half > by1;
      if (apart && 4.0 * node.half * node.half < theta2 * (dx * dx + dy * dy)) {
        list.add(node.mx, node.my, static_cast<double>(node.end - node.begin));
      } else {
        for (int32_t c = 0; c < node.children; ++c) stack[top++] = node.child + c;
      }
    }
    for (int32_t a = group.begin; a < group.end; ++a) {
      const int32_t i = order_[a];
      double sums[3];
      sum_list(list.xy.data(), nullptr, list.weight.data(), static_cast<int64_t>(list.weight.size()), y(i, 0),
               y(i, 1), /*squared=*/true, sums);
      fx[i] = sums[0];
      fy[i] = sums[1];
      sum_q[i] = sums[2] - 1.0;  // i itself is in its group's list, at distance 0
    }
  }

 private:
  struct Node {
    double cx, cy, half;
    double mx, my;           // centre of mass
    int32_t begin, end;      // the cell's points: order_[begin, end)
    int32_t child = 0;       // the first of its consecutive non-empty children
    int32_t children = 0;    // 0: a leaf
  };

  // Splits node `at` into its non-empty quadrants, down to single points (or points that coincide, or
  // depth 60), and sets the centres of mass.
  void split(int32_t at, int depth, int64_t parent_count) {
    const Matrix& y = *y_;
    const int32_t begin = nodes_[at].begin, end = nodes_[at].end, count = end - begin;
    if (count <= kGroup && parent_count > kGroup) groups_.push_back(at);
    bool coincide = true;
    for (int32_t a = begin + 1; a < end && coincide; ++a)
      coincide = y(order_[a], 0) == y(order_[begin], 0) && y(order_[a], 1) == y(order_[begin], 1);
    if (coincide || depth > 60) {
      double sx = 0, sy = 0;
      for (int32_t a = begin; a < end; ++a) {
        sx += y(order_[a], 0);
        sy += y(order_[a], 1);
      }
      nodes_[at].mx = sx / count;
      nodes_[at].my = sy / count;
      return;
    }
    // The four quadrants, (x > cx) + 2 (y > cy): x first, then y within each half.
    const double cx = nodes_[at].cx, cy = nodes_[at].cy, h = nodes_[at].half / 2.0;
    int32_t* o = order_.data();
    int32_t* mid = std::partition(o + begin, o + end, [&](int32_t i) { return !(y(i, 0) > cx); });
    int32_t* lo = std::partition(o + begin, mid, [&](int32_t i) { return !(y(i, 1) > cy); });
    int32_t* hi = std::partition(mid, o + end, [&](int32_t i) { return !(y(i, 1) > cy); });
    const int32_t bounds[4][2] = {{begin, static_cast<int32_t>(lo - o)},
                                  {static_cast<int32_t>(mid - o), static_cast<int32_t>(hi - o)},
                                  {static_cast<int32_t>(lo - o), static_cast<int32_t>(mid - o)},
                                  {static_cast<int32_t>(hi - o), end}};
    const int32_t first = static_cast<int32_t>(nodes_.size());
    for (int c = 0; c < 4; ++c)
      if (bounds[c][1] > bounds[c][0])
        nodes_.push_back(Node{cx + ((c & 1) ? h : -h), cy + ((c & 2) ? h : -h), h, 0, 0, bounds[c][0], bounds[c][1]});
    const int32_t children = static_cast<int32_t>(nodes_.size()) - first;
    nodes_[at].child = first;
    nodes_[at].children = children;
    double sx = 0, sy = 0;
    for (int32_t c = first; c < first + children; ++c) {
      split(c, depth + 1, count);
      const double k = nodes_[c].end - nodes_[c].begin;
      sx += nodes_[c].mx * k;
      sy += nodes_[c].my * k;
    }
    nodes_[at].mx = sx / count;
    nodes_[at].my = sy / count;
  }

  const Matrix* y_ = nullptr;
  std::vector<int32_t> order_;
  std::vector<Node> nodes_;
  std::vector<int32_t> groups_;
};

// Gradient of KL(P || Q) (factor 4, one degree of freedom) and, when asked, the KL itself.
double exact_gradient(const Matrix& p, double exaggeration, const Matrix& y, Matrix& grad, bool want_kl,
                      Lanes& lanes) {
  const int64_t n = y.rows();
  Matrix num(n, n);
  parallel_for(n, lanes, [&](int, int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i)
      for (int64_t j = 0; j < n; ++j) {
        const double dx = y(i, 0) - y(j, 0), dy = y(i, 1) - y(j, 1);
        num(i, j) = i == j ? 0.0 : 1.0 / (1.0 + dx * dx + dy * dy);
      }
  });
  const double z = std::max(num.sum(), kEps);
  std::vector<double> kl(static_cast<size_t>(lanes.threads), 0.0);
  parallel_for(n, lanes, [&](int t, int64_t b, int64_t e) {
    double local = 0.0;
    for (int64_t i = b; i < e; ++i) {
      double gx = 0, gy = 0;
      for (int64_t j = 0; j < n; ++j) {
        if (j == i) continue;
        const double q = std::max(num(i, j) / z, kEps), pij = exaggeration * p(i, j);
        const double m = (pij - q) * num(i, j);
        gx += m * (y(i, 0) - y(j, 0));
        gy += m * (y(i, 1) - y(j, 1));
        if (want_kl) local += pij * std::log(std::max(pij, kEps) / q);
      }
      grad(i, 0) = 4.0 * gx;
      grad(i, 1) = 4.0 * gy;
    }
    kl[t] = local;
  });
  return std::accumulate(kl.begin(), kl.end(), 0.0);
}

double barnes_hut_gradient(const SparseP& p, double exaggeration, const Matrix& y, double theta, QuadTree& tree,
                           Matrix& grad, bool want_kl, Lanes& lanes) {
  const int64_t n = y.rows();
  tree.build(y);
  std::vector<double> neg_x(n), neg_y(n), sum_q(n);
  const auto& groups = tree.groups();
  parallel_for(
      static_cast<int64_t>(groups.size()), lanes,
      [&](int, int64_t b, int64_t e) {
        List list;
        for (int64_t g = b; g < e; ++g)
          tree.repulsion(groups[g], theta * theta, list, neg_x.data(), neg_y.data(), sum_q.data());
      },
      8);
  const double z = std::max(std::accumulate(sum_q.begin(), sum_q.end(), 0.0), kEps);
  std::vector<double> kl(static_cast<size_t>(lanes.threads), 0.0);
  parallel_for(n, lanes, [&](int t, int64_t b, int64_t e) {
    double local = 0.0;
    for (int64_t i = b; i < e; ++i) {
      // The attraction: sum_j p_ij q_ij (y_i - y_j) over i's neighbours.
      double sums[3];
      sum_list(y.data(), p.col.data() + p.row[i], p.val.data() + p.row[i], p.row[i + 1] - p.row[i], y(i, 0), y(i, 1),
               /*squared=*/false, sums);
      grad(i, 0) = 4.0 * (exaggeration * sums[0] - neg_x[i] / z);
      grad(i, 1) = 4.0 * (exaggeration * sums[1] - neg_y[i] / z);
      if (want_kl)
        for (int64_t a = p.row[i]; a < p.row[i + 1]; ++a) {
          const int32_t j = p.col[a];
          const double dx = y(i, 0) - y(j, 0), dy = y(i, 1) - y(j, 1);
          const double q = 1.0 / (1.0 + dx * dx + dy * dy), pij = exaggeration * p.val[a];
          local += pij * std::log(std::max(pij, 1e-30) / std::max(q / z, 1e-30));
        }
    }
    kl[t] = local;
  });
  return std::accumulate(kl.begin(), kl.end(), 0.0);
}

}  // namespace

std::string tsne_method(int64_t n, const TsneOptions& o) {
  if (o.method != "auto") return o.method;
  return n <= o.exact_max ? "exact" : "barnes_hut";
}

Tsne tsne(const Matrix& x, const TsneOptions& o) {
  const int64_t n = x.rows();
  if (n < 4) throw std::invalid_argument("t-SNE needs at least 4 points, got " + std::to_string(n));
  if (!(o.perplexity > 0) || o.perplexity >= static_cast<double>(n - 1))
    throw std::invalid_argument("t-SNE perplexity must be in (0, n - 1) = (0, " + std::to_string(n - 1) +
                                "), got " + std::to_string(o.perplexity));
  if (o.method != "auto" && o.method != "exact" && o.method != "barnes_hut")
    throw std::invalid_argument("t-SNE method must be exact, barnes_hut or auto, got '" + o.method + "'");
  if (o.iterations < 1) throw std::invalid_argument("t-SNE iterations must be >= 1");
  Tsne out;
  out.method = tsne_method(n, o);
  const bool exact = out.method == "exact";
  Lanes lanes(o.threads);
  Matrix pd;
  SparseP ps;
  if (exact)
    pd = tsne_detail::dense_affinities(x, o.perplexity, lanes);
  else
    ps = tsne_detail::sparse_affinities(x, o.perplexity, lanes);

  // PCA initialisation scaled to a standard deviation of 1e-4 (as scikit-learn's init="pca").
  Matrix y;
  if (x.cols() >= 2) {
    y = pca(x, 2, false).projections;
  } else {
    Rng rng(o.seed);
    y.resize(n, 2);
    for (int64_t i = 0; i < n; ++i) y.row(i) << x(i, 0), rng.normal();
  }
  const double sd = std::sqrt((y.col(0).array() - y.col(0).mean()).square().sum() / static_cast<double>(n));
  y *= 1e-4 / std::max(sd, 1e-300);

  const double lr = o.learning_rate > 0 ? o.learning_rate : std::max(n / o.early_exaggeration / 4.0, 50.0);
  Matrix update = Matrix::Zero(n, 2), gains = Matrix::Ones(n, 2), grad(n, 2);
  QuadTree tree;
  for (int it = 0; it < o.iterations; ++it) {
    const bool exploring = it < o.exaggeration_iterations;
    const double exaggeration = exploring ? o.early_exaggeration : 1.0;
    const double momentum = exploring ? 0.5 : 0.8;
    const bool want_kl = (it + 1) % 50 == 0 || it + 1 == o.iterations;
    const double kl = exact ? exact_gradient(pd, exaggeration, y, grad, want_kl, lanes)
                            : barnes_hut_gradient(ps, exaggeration, y, o.theta, tree, grad, want_kl, lanes);
    if (want_kl) out.kl_history.emplace_back(it + 1, kl);
    // Delta-bar-delta gains and momentum (as scikit-learn's _gradient_descent).
    for (int64_t i = 0; i < n; ++i)
      for (int c = 0; c < 2; ++c) {
        double& g = gains(i, c);
        g = update(i, c) * grad(i, c) < 0.0 ? g + 0.2 : g * 0.8;
        g = std::max(g, 0.01);
        update(i, c) = momentum * update(i, c) - lr * g * grad(i, c);
        y(i, c) += update(i, c);
      }
  }
  out.iterations = o.iterations;
  out.perplexity = o.perplexity;
  out.kl = out.kl_history.back().second;
  out.embedding = y;
  return out;
}

}  // namespace exac::explain
