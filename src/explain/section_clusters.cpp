// Report section "Kinds of situations": t-SNE (eq. 27) and k-means cluster
// statistics (the paper's tables 6 and 8).
#include <fmt/format.h>

#include <algorithm>
#include <tuple>

#include "src/explain/report_parts.hpp"
#include "src/io/figure_scripts.hpp"

namespace exac::explain {
namespace {

// The gnuplot script of clusters.png (io::figure_script fills its {{key}} values).
constexpr const char* kClustersFigure = R"({{labels}}set key outside right
plot {{plots}}
)";


using nlohmann::json;

struct ClusterView {
  std::string name;  // pca | tsne
  const Matrix* embedding;
  const KMeans* km;
};

// Table rows, JSON and (for t-SNE) the sentences of one clustering. `tab`
// (clusters.csv, .md) has a column per mean and per std; `page`, for the
// report, one per variable ("mean ± std"), so that it fits the page.
json cluster_rows(const Recording& r, const StatesPca& s, const ClusterView& v, int k, Table& tab, Table& page,
                  std::string& sentences) {
  const int64_t n = r.steps, f = r.features;
  const Pca& sp = s.pca;
  json arr = json::array();
  for (const auto& c : cluster_stats(s.states, v.km->labels, k)) {
    // Discrete actions: how often each action is chosen; continuous ones: the mean applied value of each.
    std::vector<double> chosen(static_cast<size_t>(std::max<int64_t>(r.actions, 1)), 0.0);
    double value = 0;
    for (int64_t i = 0; i < n; ++i)
      if (v.km->labels[i] == c.cluster) {
        if (r.continuous)
          for (int64_t a = 0; a < r.actions; ++a) chosen[a] += r.action_values[i * r.actions + a];
        else
          chosen[static_cast<size_t>(r.action[i])] += 1;
        value += r.value[i];
      }
    const double size = std::max<double>(1.0, static_cast<double>(c.size));
    const auto top = static_cast<size_t>(std::max_element(chosen.begin(), chosen.end()) - chosen.begin());
    std::vector<double> shares;
    for (double k_chosen : chosen) shares.push_back(k_chosen / size);
    const std::string top_name = top < r.action_names.size() ? r.action_names[top] : std::to_string(top);
    std::string action_cell = top_name + " " + num(shares[top], 3);
    if (r.continuous) {
      action_cell.clear();
      for (int64_t a = 0; a < r.actions; ++a)
        action_cell += (a ? ", " : "") + r.action_names[a] + " " + num(shares[a], 3);
    }
    std::vector<std::string> row = {v.name == "pca" ? "PCA" : "t-SNE",
                                    std::to_string(c.cluster),
                                    std::to_string(c.size),
                                    num(c.size / static_cast<double>(n), 3),
                                    action_cell,
                                    num(value / size, 4)};
    std::vector<std::string> shown = row;
    for (size_t j = 0; j < c.mean.size(); ++j) shown.push_back(num(c.mean[j], 3) + " \u00b1 " + num(c.std[j], 3));
    page.rows.push_back(shown);
    for (double m : c.mean) row.push_back(num(m, 3));
    for (double sdv : c.std) row.push_back(num(sdv, 3));
    tab.rows.push_back(row);
    json entry = {{"cluster", c.cluster},       {"steps", c.size}, {"share", c.size / static_cast<double>(n)},
                  {"mean_value", value / size}, {"mean", c.mean},  {"std", c.std}};
    if (r.continuous) {
      entry["mean_action"] = shares;
    } else {
      entry["action_shares"] = shares;
      entry["top_action"] = top_name;
    }
    arr.push_back(entry);
    if (v.name != "tsne") continue;
    // The variable that most sets this cluster apart, in units of the overall spread.
    int64_t best = 0;
    double dev = -1;
    for (int64_t j = 0; j < f; ++j) {
      const double d = std::abs(c.mean[j] - sp.mean[j]) / sp.scale[j];
      if (d > dev) dev = d, best = j;
    }
    const std::string acts = r.continuous
                                 ? fmt::format("applies {} {:.3g} on average", r.action_names[r.value_index],
                                               shares[r.value_index])
                                 : fmt::format("chooses {} in {} of its steps", top_name, pct(shares[top]));
    sentences += fmt::format(
        "cluster {} ({} of steps) stands out by {} {} (mean {:.3g} against {:.3g} overall) and {}; ",
        c.cluster, pct(c.size / static_cast<double>(n)), c.mean[best] > sp.mean[best] ? "higher" : "lower",
        r.variables[best], c.mean[best], sp.mean[best], acts);
  }
  return {{"clusters", arr}, {"inertia", v.km->inertia}};
}

Figure cluster_figure(const Recording& r, const StatesPca& s, const ClusterView& v, int k, double kl,
                      Output& out) {
  const int64_t n = r.steps;
  const Matrix& emb = *v.embedding;
  std::string dat = "# x y cluster episode step\n";
  for (int64_t i = 0; i < n; ++i)
    dat += fmt::format("{} {} {} {} {}\n", emb(i, 0), emb.cols() > 1 ? emb(i, 1) : 0.0, v.km->labels[i],
                       r.episode[i], r.step[i]);
  out.write(v.name + "_clusters.dat", dat);
  std::string plots;
  for (int c = 0; c < k; ++c)
    plots += fmt::format(
        "{}'{}_clusters.dat' using ($3=={} ? $1 : 1/0):2 with points pt 7 ps 0.4 lc {} title 'cluster {}'",
        c ? ", " : "", v.name, c, c + 1, c);
  const bool is_pca = v.name == "pca";
  const auto& ratio = s.pca.explained_variance_ratio;
  const std::string labels =
      is_pca ? fmt::format(
                   "set xlabel 'PC1 ({})'\nset ylabel 'PC2 ({})'\nset title 'States on their first two "
                   "principal components, coloured by k-means cluster'\n",
                   pct(ratio[0]), r.features > 1 ? pct(ratio[1]) : "")
             : fmt::format(
                   "set xlabel 't-SNE 1'\nset ylabel 't-SNE 2'\nset title 't-SNE of the states (KL {:.3f}), "
                   "coloured by k-means cluster'\n",
                   kl);
  out.write(v.name + "_clusters.gp", io::figure_script(kClustersFigure, v.name + "_clusters", 800, 650,
                                                       {{"labels", labels}, {"plots", plots}}));
  return {v.name + "_clusters",
          is_pca ? "PCA of states" : "t-SNE of states",
          is_pca
              ? "Every recorded state on the first two principal components, coloured by its k-means cluster "
                "(table: clusters, PCA rows)."
              : "A t-SNE map of the states, coloured by k-means cluster (table: clusters, t-SNE rows).",
          {v.name + "_clusters.dat"}};
}

}  // namespace

Tsne states_tsne(const Matrix& states, const ExplainOptions& o) {
  const int64_t n = states.rows(), f = states.cols();
  const Pca p = pca(states, 0, true);
  TsneOptions to;
  to.perplexity = std::min(o.perplexity, static_cast<double>(n - 1) / 3.0);
  to.method = o.tsne_method;
  to.iterations = o.tsne_iterations;
  to.seed = o.seed;
  Matrix z = states;  // t-SNE of the standardised states (as the PCA)
  for (int64_t j = 0; j < f; ++j) z.col(j) = (z.col(j).array() - p.mean[j]) / p.scale[j];
  return tsne(z, to);
}

Section clusters_section(const Recording& r, const StatesPca& s, const ExplainOptions& o, const Tsne& ts,
                         Output& out) {
  Section sec{"clusters", "Kinds of situations: t-SNE and clusters", "", {}, "", {"tsne_clusters", "#table"}};
  const int64_t n = r.steps, f = r.features;
  const int k = static_cast<int>(std::min<int64_t>(o.clusters, n));
  const Matrix pc2 = s.pca.projections.leftCols(std::min<int64_t>(2, f));
  const KMeans kp = kmeans(pc2, k, o.seed), kt = kmeans(ts.embedding, k, o.seed);
  Table tab{{"embedding", "cluster", "steps", "share",
             r.continuous ? "mean action" : "most chosen action (share)", "mean value"},
            {}};
  for (const auto& v : r.variables) tab.header.push_back(v + " mean");
  for (const auto& v : r.variables) tab.header.push_back(v + " std");
  Table page{std::vector<std::string>(tab.header.begin(), tab.header.begin() + 6), {}};
  for (const auto& v : r.variables) page.header.push_back(v + " (mean \u00b1 std)");
  json j = {{"variables", r.variables},
            {"k", k},
            {"tsne",
             {{"method", ts.method},
              {"perplexity", ts.perplexity},
              {"iterations", ts.iterations},
              {"kl_divergence", ts.kl}}}};
  std::string sentences;
  const std::vector<ClusterView> views = {{"pca", &pc2, &kp}, {"tsne", &ts.embedding, &kt}};
  for (const auto& v : views) j[v.name] = cluster_rows(r, s, v, k, tab, page, sentences);
  out.tables("clusters", tab, j);
  sec.table_html = page.html();
  if (sentences.size() > 2) sentences.resize(sentences.size() - 2);
  sec.reading = fmt::format(
      "t-SNE ({}, perplexity {:.0f}, {} iterations) reached a KL divergence of {:.3f}. k-means with k = {} "
      "on the "
      "t-SNE map: {}.",
      ts.method == "exact" ? "exact" : "Barnes-Hut", ts.perplexity, ts.iterations, ts.kl, k, sentences);
  for (const auto& v : views) sec.figures.push_back(cluster_figure(r, s, v, k, ts.kl, out));
  return sec;
}

}  // namespace exac::explain
