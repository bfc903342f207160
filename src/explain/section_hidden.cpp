// Report section "What the memory holds": PCA of the hidden states and their
// dynamics (the paper's table 9 and figures 7-8).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "src/explain/report_parts.hpp"
#include "src/io/figure_scripts.hpp"

namespace exac::explain {
namespace {

using nlohmann::json;

// One path's hidden-state PCA: table rows, JSON, its sentence and its episode-0 projections.
struct PathPca {
  json j;
  std::string sentence, dat, plot;
};

PathPca path_pca(const Recording& r, const StatesPca& s, const std::string& path, Table& tab) {
  const int64_t n = r.steps, f = r.features, h = r.hidden_size.at(path);
  const Pca hp = pca(matrix(r.hidden.at(path), n, h), static_cast<int>(std::min<int64_t>(10, h)), false);
  double cum = 0;
  int for90 = -1;
  json comps = json::array();
  for (size_t c = 0; c < hp.explained_variance_ratio.size(); ++c) {
    cum += hp.explained_variance_ratio[c];
    if (for90 < 0 && cum >= 0.9) for90 = static_cast<int>(c + 1);
    std::vector<double> corr;
    std::vector<std::string> row = {path, fmt::format("PC{}", c + 1), num(hp.explained_variance_ratio[c], 3),
                                    num(cum, 3)};
    for (int64_t v = 0; v < f; ++v) {
      corr.push_back(correlation(hp.projections.col(static_cast<int64_t>(c)), s.states.col(v)));
      row.push_back(num(corr.back(), 2));
    }
    if (c < 5) tab.rows.push_back(row);
    comps.push_back({{"component", c + 1},
                     {"explained_variance_ratio", hp.explained_variance_ratio[c]},
                     {"cumulative", cum},
                     {"correlation_with_state", corr}});
  }
  PathPca out;
  out.j = {{"hidden_units", h}, {"components", comps}, {"components_for_90_percent", for90}};
  std::vector<double> c1;
  for (int64_t v = 0; v < f; ++v) c1.push_back(std::abs(correlation(hp.projections.col(0), s.states.col(v))));
  const int64_t best = std::max_element(c1.begin(), c1.end()) - c1.begin();
  out.sentence = fmt::format(
      "The {} path's {} hidden units are {}: {}; its PC1 ({} of the variance) follows {} (|r| = {:.2f}). ",
      path, h, for90 > 0 && for90 <= 3 ? "low-dimensional" : "spread over many directions",
      for90 > 0 ? fmt::format("{} component{} explain 90% of their variance", for90, for90 == 1 ? "" : "s")
                : "10 components explain less than 90% of their variance",
      pct(hp.explained_variance_ratio[0]), r.variables[best], c1[best]);
  const auto [b0, e0] = first_episode(r);
  const int shown = std::min<int>(3, static_cast<int>(hp.projections.cols()));
  out.dat = "# step PC1 PC2 PC3 of the " + path + " path's hidden state\n";
  for (int64_t i = b0; i < e0; ++i) {
    out.dat += std::to_string(r.step[i]);
    for (int c = 0; c < shown; ++c) out.dat += fmt::format(" {}", hp.projections(i, c));
    out.dat += "\n";
  }
  for (int c = 0; c < shown; ++c)
    out.plot += fmt::format("{}'hidden_pca_{}.dat' using 1:{} with lines lw 1.5 title 'PC{}'", c ? ", " : "",
                            path, c + 2, c + 1);
  return out;
}

// The state variables beside the first path's hidden units over episode 0 (fig. 7).
Figure hidden_dynamics(const Recording& r, Output& out) {
  const int64_t f = r.features;
  const std::string path = r.hidden.begin()->first;
  const int64_t h = r.hidden_size.at(path);
  const auto& hs = r.hidden.begin()->second;
  const auto [b0, e0] = first_episode(r);
  std::string sd = "# step";
  for (const auto& v : r.variables) sd += " norm_" + v;
  sd += "\n";
  for (int64_t i = b0; i < e0; ++i) {
    sd += std::to_string(r.step[i]);
    for (int64_t j = 0; j < f; ++j) sd += fmt::format(" {}", r.normalized[i * f + j]);
    sd += "\n";
  }
  std::string hd = "# rows: hidden unit, columns: step of episode " + std::to_string(r.episode[0]) + "\n";
  double big = 1e-6;
  for (int64_t u = 0; u < h; ++u) {
    for (int64_t i = b0; i < e0; ++i) {
      hd += fmt::format("{}{:.4g}", i > b0 ? " " : "", hs[i * h + u]);
      big = std::max(big, static_cast<double>(std::abs(hs[i * h + u])));
    }
    hd += "\n";
  }
  out.write("hidden_states.dat", sd);
  out.write("hidden_units.dat", hd);
  std::string lines;
  for (int64_t j = 0; j < f; ++j)
    lines += fmt::format("{}'hidden_states.dat' using 1:{} with lines lw 1.5 title '{}'", j ? ", " : "",
                         j + 2, r.variables[j]);
  out.write("hidden_dynamics.gp", io::figure_script("hidden_dynamics", "hidden_dynamics", 1000, 700,
                                                    {{"episode", std::to_string(r.episode[0])},
                                                     {"lines", lines},
                                                     {"path", path},
                                                     {"low", fmt::format("{}", -big)},
                                                     {"high", fmt::format("{}", big)},
                                                     {"xmax", fmt::format("{}", e0 - b0 - 0.5)},
                                                     {"ymax", fmt::format("{}", h - 0.5)}}));
  return {"hidden_dynamics",
          "Hidden-state dynamics",
          "The state variables over one episode (top) beside the hidden units of the " + path +
              " path (bottom), step by step (fig. 7).",
          {"hidden_states.dat", "hidden_units.dat"}};
}

}  // namespace

Section hidden_section(const Recording& r, const StatesPca& s, Output& out) {
  if (r.hidden.empty()) return {};
  Section sec{"hidden_pca", "What the memory holds: hidden states",     "", {},
              "",           {"#table", "hidden_pca", "hidden_dynamics"}};
  Table tab{{"path", "component", "explained variance ratio", "cumulative"}, {}};
  for (const auto& v : r.variables) tab.header.push_back("correlation with " + v);
  json j = json::object();
  std::string plots;
  Figure fig{"hidden_pca",
             "Hidden states over time (PCA)",
             "The first principal components of each path's hidden state over one episode (fig. 8).",
             {}};
  for (const auto& [path, hs] : r.hidden) {
    const PathPca p = path_pca(r, s, path, tab);
    j[path] = p.j;
    sec.reading += p.sentence;
    out.write("hidden_pca_" + path + ".dat", p.dat);
    fig.data.push_back("hidden_pca_" + path + ".dat");
    plots += "set title 'Hidden state of the " + path + " path, first principal components'\nplot " + p.plot +
             "\n";
  }
  out.tables("hidden_pca", tab, j);
  sec.table_html = tab.html();
  const int paths = static_cast<int>(r.hidden.size());
  out.write("hidden_pca.gp", io::figure_script("hidden_pca", "hidden_pca", 1000, 300 * paths + 100,
                                               {{"rows", std::to_string(paths)},
                                                {"episode", std::to_string(r.episode[0])},
                                                {"plots", plots}}));
  sec.figures.push_back(fig);
  sec.figures.push_back(hidden_dynamics(r, out));
  return sec;
}

}  // namespace exac::explain
