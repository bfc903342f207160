// Report section "The shape of the states": PCA of the states (eq. 26).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "src/explain/report_parts.hpp"

namespace exac::explain {
namespace {

using nlohmann::json;

// "var (+0.71) and var (-0.70)": the two largest loadings of component c.
std::string top_loadings(const Pca& p, const std::vector<std::string>& vars, int64_t c) {
  const int64_t f = static_cast<int64_t>(vars.size());
  std::vector<std::pair<double, int64_t>> v;
  for (int64_t j = 0; j < f; ++j) v.push_back({std::abs(p.components(c, j)), j});
  std::sort(v.rbegin(), v.rend());
  std::string s = fmt::format("{} ({:+.2f})", vars[v[0].second], p.components(c, v[0].second));
  if (f > 1) s += fmt::format(" and {} ({:+.2f})", vars[v[1].second], p.components(c, v[1].second));
  return s;
}

}  // namespace

Section pca_section(const Recording& r, const StatesPca& s, Output& out) {
  Section sec{"pca", "The shape of the states: PCA", "", {}, "", {"#table", "pca_clusters"}};
  const auto& vars = r.variables;
  const int64_t f = r.features;
  const Pca& sp = s.pca;
  Table tab{{"component", "explained variance ratio"}, {}};
  for (const auto& v : vars) tab.header.push_back("loading " + v);
  json comps = json::array();
  for (int64_t c = 0; c < sp.components.rows(); ++c) {
    std::vector<std::string> row = {fmt::format("PC{}", c + 1), num(sp.explained_variance_ratio[c], 3)};
    std::vector<double> load;
    for (int64_t j = 0; j < f; ++j) {
      row.push_back(num(sp.components(c, j), 3));
      load.push_back(sp.components(c, j));
    }
    tab.rows.push_back(row);
    comps.push_back({{"component", c + 1},
                     {"explained_variance", sp.explained_variance[c]},
                     {"explained_variance_ratio", sp.explained_variance_ratio[c]},
                     {"loadings", load}});
  }
  out.tables("pca", tab,
             {{"variables", vars},
              {"standardized", true},
              {"mean", sp.mean},
              {"std", sp.scale},
              {"components", comps}});
  sec.table_html = tab.html();
  sec.reading = fmt::format("PC1 explains {} of the (standardised) state variance and loads mostly on {}",
                            pct(sp.explained_variance_ratio[0]), top_loadings(sp, vars, 0));
  if (f > 1)
    sec.reading += fmt::format("; PC2 explains {} and loads on {}", pct(sp.explained_variance_ratio[1]),
                               top_loadings(sp, vars, 1));
  sec.reading += ".";
  return sec;
}

}  // namespace exac::explain
