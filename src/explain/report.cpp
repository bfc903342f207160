#include "src/explain/report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>

#include "src/explain/analysis.hpp"
#include "src/io/config.hpp"
#include "src/io/figures.hpp"
#include "src/io/files.hpp"
#include "src/version.hpp"

namespace exac::explain {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string num(double v, int digits = 4) {
  if (!std::isfinite(v)) return "nan";
  return fmt::format("{:.{}g}", v, digits);
}
std::string pct(double share) { return fmt::format("{:.0f}%", 100.0 * share); }

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

// A table written as CSV, Markdown and HTML.
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string csv() const {
    auto line = [](const std::vector<std::string>& r) {
      std::string s;
      for (size_t i = 0; i < r.size(); ++i) s += (i ? "," : "") + r[i];
      return s + "\n";
    };
    std::string s = line(header);
    for (const auto& r : rows) s += line(r);
    return s;
  }
  std::string md() const {
    auto line = [](const std::vector<std::string>& r) {
      std::string s = "|";
      for (const auto& c : r) s += " " + c + " |";
      return s + "\n";
    };
    std::string s = line(header) + "|";
    for (size_t i = 0; i < header.size(); ++i) s += " --- |";
    s += "\n";
    for (const auto& r : rows) s += line(r);
    return s;
  }
  std::string html() const {
    std::string s = "<table><tr>";
    for (const auto& h : header) s += "<th>" + html_escape(h) + "</th>";
    s += "</tr>\n";
    for (const auto& r : rows) {
      s += "<tr>";
      for (const auto& c : r) s += "<td>" + html_escape(c) + "</td>";
      s += "</tr>\n";
    }
    return s + "</table>\n";
  }
};

class Output {
 public:
  explicit Output(std::string dir) : dir_(std::move(dir)) {}
  void write(const std::string& name, const std::string& text) {
    io::write_file_atomic(dir_ + "/" + name, text);
    written_.push_back(name);
  }
  void tables(const std::string& stem, const Table& t, const json& j) {
    write(stem + ".json", j.dump(1) + "\n");
    write(stem + ".csv", t.csv());
    write(stem + ".md", t.md());
  }
  const std::string& dir() const { return dir_; }
  std::vector<std::string> written_;

 private:
  std::string dir_;
};

// One figure: its data files and script; rendered together at the end.
struct Figure {
  std::string name, title, caption;  // name.png, name.gp
};

std::string png_header(const std::string& name, int w = 900, int h = 500) {
  return fmt::format("set terminal pngcairo noenhanced size {},{} font ',10'\nset output '{}.png'\n", w, h, name);
}

Matrix matrix(const std::vector<float>& v, int64_t rows, int64_t cols) { return from_rows(v.data(), rows, cols); }

double correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const Eigen::VectorXd x = a.array() - a.mean(), y = b.array() - b.mean();
  const double d = std::sqrt(x.squaredNorm() * y.squaredNorm());
  return d > 0 ? x.dot(y) / d : 0.0;
}

// Rows of episode 0 (the figures of dynamics follow one episode).
std::pair<int64_t, int64_t> first_episode(const Recording& r) {
  int64_t end = 0;
  while (end < r.steps && r.episode[end] == r.episode[0]) ++end;
  return {0, end};
}

std::string steps_csv(const Recording& r) {
  const int64_t f = r.features, t = r.window, a = r.actions;
  std::string h = "episode,step";
  for (const auto& v : r.variables) h += ",obs_" + v;
  for (const auto& v : r.variables) h += ",norm_" + v;
  h += ",action";
  for (int64_t k = 0; k < a; ++k) h += fmt::format(",prob_{}", k);
  h += ",value";
  const bool att = !r.actor_temporal.empty();
  if (att) {
    for (const char* who : {"actor", "critic"}) {
      for (int64_t k = 0; k < t; ++k) h += fmt::format(",{}_temporal_{}", who, k);
      for (const auto& v : r.variables) h += fmt::format(",{}_feature_{}", who, v);
    }
  }
  const std::vector<std::pair<std::string, const std::vector<float>*>> sal = {
      {"saliency_grad_policy", &r.grad_policy}, {"saliency_grad_value", &r.grad_value},
      {"saliency_ig_policy", &r.ig_policy},     {"saliency_ig_value", &r.ig_value}};
  for (const auto& [name, v] : sal)
    if (!v->empty())
      for (const auto& var : r.variables) h += "," + name + "_" + var;
  for (const auto& [path, hs] : r.hidden)
    for (int64_t k = 0; k < r.hidden_size.at(path); ++k) h += fmt::format(",hidden_{}_{}", path, k);
  std::string s = h + "\n";
  s.reserve(static_cast<size_t>(r.steps) * 800);
  for (int64_t i = 0; i < r.steps; ++i) {
    s += fmt::format("{},{}", r.episode[i], r.step[i]);
    for (int64_t j = 0; j < f; ++j) s += fmt::format(",{:.9g}", r.raw[i * f + j]);
    for (int64_t j = 0; j < f; ++j) s += fmt::format(",{:.7g}", r.normalized[i * f + j]);
    s += fmt::format(",{}", r.action[i]);
    for (int64_t k = 0; k < a; ++k) s += fmt::format(",{:.6g}", r.probs[i * a + k]);
    s += fmt::format(",{:.6g}", r.value[i]);
    if (att) {
      auto add = [&](const std::vector<float>& v, int64_t w) {
        for (int64_t k = 0; k < w; ++k) s += fmt::format(",{:.5g}", v[i * w + k]);
      };
      add(r.actor_temporal, t);
      add(r.actor_feature, f);
      add(r.critic_temporal, t);
      add(r.critic_feature, f);
    }
    for (const auto& [name, v] : sal) {
      if (v->empty()) continue;
      for (int64_t j = 0; j < f; ++j) {
        double sum = 0;  // over the window steps
        for (int64_t k = 0; k < t; ++k) sum += std::abs((*v)[(i * t + k) * f + j]);
        s += fmt::format(",{:.5g}", sum);
      }
    }
    for (const auto& [path, hs] : r.hidden) {
      const int64_t w = r.hidden_size.at(path);
      for (int64_t k = 0; k < w; ++k) s += fmt::format(",{:.5g}", hs[i * w + k]);
    }
    s += "\n";
  }
  return s;
}

std::string argmax_name(const std::vector<std::string>& names, const std::vector<double>& v) {
  return names[std::max_element(v.begin(), v.end()) - v.begin()];
}

}  // namespace

std::vector<SaliencyRow> saliency_table(const Recording& r) {
  std::vector<SaliencyRow> rows(r.features);
  auto fill = [&](const std::vector<float>& v, double SaliencyRow::*field) {
    if (v.empty()) return;
    const auto share = importance(v, r.steps, r.window, r.features);
    for (int64_t j = 0; j < r.features; ++j) rows[j].*field = share[j];
  };
  for (int64_t j = 0; j < r.features; ++j) rows[j].variable = r.variables[j];
  fill(r.grad_policy, &SaliencyRow::grad_policy);
  fill(r.grad_value, &SaliencyRow::grad_value);
  fill(r.ig_policy, &SaliencyRow::ig_policy);
  fill(r.ig_value, &SaliencyRow::ig_value);
  return rows;
}

ExplainResult explain(const std::string& checkpoint, const ExplainOptions& o,
                      const std::function<void(const std::string&)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  if (o.out.empty()) throw io::UsageError("--out DIR is required");
  if (o.clusters < 1) throw io::UsageError("--clusters must be >= 1, got " + std::to_string(o.clusters));
  if (!(o.perplexity > 0)) throw io::UsageError("--perplexity must be > 0");
  if (o.tsne_method != "auto" && o.tsne_method != "exact" && o.tsne_method != "barnes_hut")
    throw io::UsageError("--tsne-method must be auto, exact or barnes_hut, got '" + o.tsne_method + "'");
  if (o.tsne_iterations < 250)
    throw io::UsageError("--tsne-iterations must be >= 250, got " + std::to_string(o.tsne_iterations));
  validate(o.record);  // before any progress line

  progress(fmt::format("recording {} greedy episodes of {} (seeds {}-{}) with saliency", o.record.episodes,
                       checkpoint, o.record.seed, o.record.seed + o.record.episodes - 1));
  const Recording r = record(checkpoint, o.record);
  const int64_t n = r.steps, f = r.features, t = r.window;
  if (n < std::max<int64_t>(10, o.clusters))
    throw io::UsageError(fmt::format("only {} steps were recorded; play more --episodes", n));
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec) throw std::runtime_error("cannot create output directory '" + o.out + "': " + ec.message());
  Output out(o.out);
  ExplainResult result;
  std::vector<Figure> figures;
  std::map<std::string, std::string> readings;  // section -> sentences
  std::map<std::string, std::string> html_tables;
  const auto& vars = r.variables;
  const double mean_reward =
      std::accumulate(r.episode_rewards.begin(), r.episode_rewards.end(), 0.0) / r.episode_rewards.size();
  readings["episodes"] = fmt::format(
      "The {} agent ({}{}) played {} greedy episodes of {} on unseen seeds: mean reward {:.1f} (min {:.0f}, "
      "max {:.0f}), {} steps recorded.",
      r.model_kind, r.model_kind == "model4" ? "mode " + r.mode + ", " : "", checkpoint, r.episode_rewards.size(),
      r.env_name, mean_reward, *std::min_element(r.episode_rewards.begin(), r.episode_rewards.end()),
      *std::max_element(r.episode_rewards.begin(), r.episode_rewards.end()), n);

  progress("writing steps.csv");
  out.write("steps.csv", steps_csv(r));

  // ---- saliency ------------------------------------------------------------------------------
  progress("saliency tables and figures");
  const auto sal = saliency_table(r);
  {
    Table tab{{"variable", "policy (gradient)", "value (gradient)", "policy (integrated gradients)",
               "value (integrated gradients)"},
              {}};
    json j = {{"variables", vars}, {"method_notes", "shares of |saliency| summed over window steps, averaged over "
                                                    "steps; each column sums to 1"}};
    std::vector<double> gp, gv, ip, iv;
    for (const auto& s : sal) {
      tab.rows.push_back({s.variable, num(s.grad_policy, 3), num(s.grad_value, 3), num(s.ig_policy, 3),
                          num(s.ig_value, 3)});
      gp.push_back(s.grad_policy);
      gv.push_back(s.grad_value);
      ip.push_back(s.ig_policy);
      iv.push_back(s.ig_value);
    }
    j["gradient"] = {{"policy", gp}, {"value", gv}};
    j["integrated_gradients"] = {{"policy", ip}, {"value", iv}, {"steps", o.record.ig_steps}, {"baseline", "zero window"}};
    out.tables("saliency", tab, j);
    html_tables["saliency"] = tab.html();
    std::string dat = "# variable policy_grad value_grad policy_ig value_ig (shares)\n";
    for (const auto& s : sal)
      dat += fmt::format("{} {} {} {} {}\n", s.variable, s.grad_policy, s.grad_value, s.ig_policy, s.ig_value);
    out.write("saliency_bars.dat", dat);
    out.write("saliency_bars.gp",
              png_header("saliency_bars") +
                  "set style data histograms\nset style histogram clustered gap 1\nset style fill solid 0.8 "
                  "border -1\nset ylabel 'share of saliency'\nset yrange [0:*]\nset key top right\nset grid ytics\n"
                  "set title 'Saliency per state variable (eq. 25): |gradient| and integrated gradients'\n"
                  "plot 'saliency_bars.dat' using 2:xtic(1) title 'policy, gradient', '' using 3 title 'value, "
                  "gradient', '' using 4 title 'policy, integrated gradients', '' using 5 title 'value, "
                  "integrated gradients'\n");
    figures.push_back({"saliency_bars", "Saliency per variable",
                       "Share of each state variable in the saliency of the chosen action's log-probability "
                       "(policy) and of the value, by the absolute gradient and by integrated gradients."});
    const std::string top = argmax_name(vars, gp), top_value = argmax_name(vars, gv);
    const double top_share = *std::max_element(gp.begin(), gp.end());
    readings["saliency"] = fmt::format(
        "{} carries {} of the policy's saliency (integrated gradients: {}); the value depends most on {} ({}).",
        top, pct(top_share), pct(ip[std::max_element(gp.begin(), gp.end()) - gp.begin()]), top_value,
        pct(*std::max_element(gv.begin(), gv.end())));

    // Heat map over window steps x variables (mean |gradient| of the policy).
    std::vector<double> heat(t * f, 0.0);
    for (int64_t i = 0; i < n; ++i)
      for (int64_t k = 0; k < t * f; ++k) heat[k] += std::abs(r.grad_policy[i * t * f + k]) / n;
    std::string hm = "# rows: window step (0 oldest), columns: variables; mean |d log pi(a*) / d input|\n";
    double newest = 0, total = 0;
    for (int64_t k = 0; k < t; ++k) {
      for (int64_t j = 0; j < f; ++j) {
        hm += fmt::format("{}{}", j ? " " : "", heat[k * f + j]);
        total += heat[k * f + j];
        if (k == t - 1) newest += heat[k * f + j];
      }
      hm += "\n";
    }
    out.write("saliency_heatmap.dat", hm);
    std::string xt;
    for (int64_t j = 0; j < f; ++j) xt += fmt::format("{}'{}' {}", j ? ", " : "", vars[j], j);
    out.write("saliency_heatmap.gp",
              png_header("saliency_heatmap", 800, 520) + "set title 'Policy saliency over the window'\n" +
                  "set xtics (" + xt + ")\nset ylabel 'window step (0 oldest, " + std::to_string(t - 1) +
                  " newest)'\nset ytics 1\n" + fmt::format("set xrange [-0.5:{}]\nset yrange [-0.5:{}]\n", f - 0.5, t - 0.5) +
                  "set cblabel 'mean |gradient|'\nset palette defined (0 'white', 1 "
                  "'#fdae61', 2 '#d7191c')\nunset key\nplot 'saliency_heatmap.dat' matrix with image\n");
    figures.push_back({"saliency_heatmap", "Saliency over the window",
                       "Mean absolute gradient of the chosen action's log-probability with respect to each input "
                       "of the window: which past steps and which variables the decision reads."});
    if (t > 1)
      readings["saliency"] += fmt::format(" {} of the policy's gradient falls on the newest observation, {} on the {} "
                                          "earlier ones.",
                                          pct(newest / std::max(total, 1e-300)),
                                          pct(1 - newest / std::max(total, 1e-300)), t - 1);
  }

  // ---- attention -----------------------------------------------------------------------------
  if (!r.actor_temporal.empty()) {
    progress("attention");
    const auto [b0, e0] = first_episode(r);
    std::vector<double> at(t, 0.0), ct(t, 0.0), af(f, 0.0);
    std::vector<int64_t> full(t, 0);
    for (int64_t i = 0; i < n; ++i) {
      for (int64_t k = 0; k < t; ++k) {
        at[k] += r.actor_temporal[i * t + k] / n;
        ct[k] += r.critic_temporal[i * t + k] / n;
      }
      for (int64_t j = 0; j < f; ++j) af[j] += r.actor_feature[i * f + j] / n;
    }
    std::string td = "# window_step actor_mean critic_mean (temporal attention, all steps)\n";
    for (int64_t k = 0; k < t; ++k) td += fmt::format("{} {} {}\n", k, at[k], ct[k]);
    out.write("attention_temporal.dat", td);
    std::string fd = "# step";
    for (const auto& v : vars) fd += " " + v;
    fd += " (actor feature attention, episode " + std::to_string(r.episode[0]) + ")\n";
    for (int64_t i = b0; i < e0; ++i) {
      fd += std::to_string(r.step[i]);
      for (int64_t j = 0; j < f; ++j) fd += fmt::format(" {}", r.actor_feature[i * f + j]);
      fd += "\n";
    }
    out.write("attention_feature.dat", fd);
    std::string plots;
    for (int64_t j = 0; j < f; ++j)
      plots += fmt::format("{}'attention_feature.dat' using 1:{} with lines lw 1.5 title '{}'", j ? ", " : "",
                           j + 2, vars[j]);
    out.write("attention.gp",
              png_header("attention", 1100, 450) +
                  "set multiplot layout 1,2\nset title 'Temporal attention (mean over steps)'\nset xlabel 'window "
                  "step (0 oldest)'\nset ylabel 'weight'\nset yrange [0:*]\nset style fill solid 0.7\nset boxwidth "
                  "0.4\n" + fmt::format("set xrange [-0.6:{}]\nset xtics 1\n", t - 0.4) + "plot 'attention_temporal.dat' using ($1-0.2):2 with boxes title 'actor', '' using "
                  "($1+0.2):3 with boxes title 'critic'\nset title 'Actor feature attention over episode " +
                  std::to_string(r.episode[0]) +
                  "'\nset xlabel 'step'\nset yrange [0:1.05]\nset xrange [*:*]\nset key below\nplot " + plots + "\nunset multiplot\n");
    figures.push_back({"attention", "Attention",
                       "Left: the actor's and the critic's temporal attention per window position, averaged over "
                       "all steps (eq. 17). Right: the actor's feature attention over one episode."});
    readings["attention"] = fmt::format(
        "The actor puts {} of its temporal attention on the newest step (the critic {}); its feature attention "
        "favours {} (mean weight {:.2f}).",
        pct(at[t - 1]), pct(ct[t - 1]), argmax_name(vars, af), *std::max_element(af.begin(), af.end()));
  }

  // ---- PCA of states (eq. 26) --------------------------------------------------------------------
  progress("PCA of states and of hidden states");
  const Matrix states = matrix(r.raw, n, f);
  const Pca sp = pca(states, 0, /*standardize=*/true);
  {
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
               {{"variables", vars}, {"standardized", true}, {"mean", sp.mean}, {"std", sp.scale}, {"components", comps}});
    html_tables["pca"] = tab.html();
    auto loads = [&](int c) {
      std::vector<std::pair<double, int>> v;
      for (int64_t j = 0; j < f; ++j) v.push_back({std::abs(sp.components(c, j)), static_cast<int>(j)});
      std::sort(v.rbegin(), v.rend());
      std::string s = fmt::format("{} ({:+.2f})", vars[v[0].second], sp.components(c, v[0].second));
      if (f > 1) s += fmt::format(" and {} ({:+.2f})", vars[v[1].second], sp.components(c, v[1].second));
      return s;
    };
    readings["pca"] = fmt::format("PC1 explains {} of the (standardised) state variance and loads mostly on {}",
                                  pct(sp.explained_variance_ratio[0]), loads(0));
    if (f > 1)
      readings["pca"] += fmt::format("; PC2 explains {} and loads on {}", pct(sp.explained_variance_ratio[1]), loads(1));
    readings["pca"] += ".";
  }

  // ---- PCA of hidden states, per path (the paper's table 9, fig. 8) ---------------------------------
  if (!r.hidden.empty()) {
    Table tab{{"path", "component", "explained variance ratio", "cumulative"}, {}};
    for (const auto& v : vars) tab.header.push_back("correlation with " + v);
    json j = json::object();
    std::string sentences;
    const auto [b0, e0] = first_episode(r);
    std::string gp = png_header("hidden_pca", 1000, 300 * static_cast<int>(r.hidden.size()) + 100) +
                     fmt::format("set multiplot layout {},1\nset xlabel 'step of episode {}'\nset ylabel 'projection'\n",
                                 r.hidden.size(), r.episode[0]);
    for (const auto& [path, hs] : r.hidden) {
      const int64_t h = r.hidden_size.at(path);
      const Matrix hm = matrix(hs, n, h);
      const Pca hp = pca(hm, static_cast<int>(std::min<int64_t>(10, h)), false);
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
          corr.push_back(correlation(hp.projections.col(static_cast<int64_t>(c)), states.col(v)));
          row.push_back(num(corr.back(), 2));
        }
        if (c < 5) tab.rows.push_back(row);
        comps.push_back({{"component", c + 1},
                         {"explained_variance_ratio", hp.explained_variance_ratio[c]},
                         {"cumulative", cum},
                         {"correlation_with_state", corr}});
      }
      j[path] = {{"hidden_units", h}, {"components", comps}, {"components_for_90_percent", for90}};
      std::vector<double> c1;
      for (int64_t v = 0; v < f; ++v) c1.push_back(std::abs(correlation(hp.projections.col(0), states.col(v))));
      const int64_t best = std::max_element(c1.begin(), c1.end()) - c1.begin();
      sentences += fmt::format(
          "The {} path's {} hidden units are {}: {}; its PC1 ({} of the variance) follows {} (|r| = {:.2f}). ",
          path, h, for90 > 0 && for90 <= 3 ? "low-dimensional" : "spread over many directions",
          for90 > 0 ? fmt::format("{} component{} explain 90% of their variance", for90, for90 == 1 ? "" : "s")
                    : "10 components explain less than 90% of their variance",
          pct(hp.explained_variance_ratio[0]), vars[best], c1[best]);
      std::string dat = "# step PC1 PC2 PC3 of the " + path + " path's hidden state\n";
      for (int64_t i = b0; i < e0; ++i) {
        dat += std::to_string(r.step[i]);
        for (int c = 0; c < std::min<int>(3, static_cast<int>(hp.projections.cols())); ++c)
          dat += fmt::format(" {}", hp.projections(i, c));
        dat += "\n";
      }
      out.write("hidden_pca_" + path + ".dat", dat);
      std::string plot;
      for (int c = 0; c < std::min<int>(3, static_cast<int>(hp.projections.cols())); ++c)
        plot += fmt::format("{}'hidden_pca_{}.dat' using 1:{} with lines lw 1.5 title 'PC{}'", c ? ", " : "", path,
                            c + 2, c + 1);
      gp += "set title 'Hidden state of the " + path + " path, first principal components'\nplot " + plot + "\n";
    }
    out.tables("hidden_pca", tab, j);
    html_tables["hidden_pca"] = tab.html();
    out.write("hidden_pca.gp", gp + "unset multiplot\n");
    figures.push_back({"hidden_pca", "Hidden states over time (PCA)",
                       "The first principal components of each path's hidden state over one episode (fig. 8)."});
    readings["hidden_pca"] = sentences;

    // Hidden-state dynamics beside the state variables (fig. 7), first path.
    const std::string path = r.hidden.begin()->first;
    const int64_t h = r.hidden_size.at(path);
    const auto& hs = r.hidden.begin()->second;
    std::string sd = "# step";
    for (const auto& v : vars) sd += " norm_" + v;
    sd += "\n";
    std::string hd = "# rows: hidden unit, columns: step of episode " + std::to_string(r.episode[0]) + "\n";
    for (int64_t i = b0; i < e0; ++i) {
      sd += std::to_string(r.step[i]);
      for (int64_t j = 0; j < f; ++j) sd += fmt::format(" {}", r.normalized[i * f + j]);
      sd += "\n";
    }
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
      lines += fmt::format("{}'hidden_states.dat' using 1:{} with lines lw 1.5 title '{}'", j ? ", " : "", j + 2,
                           vars[j]);
    out.write("hidden_dynamics.gp",
              png_header("hidden_dynamics", 1000, 700) +
                  "set multiplot layout 2,1\nset title 'State variables (normalised, as the model saw them), episode " +
                  std::to_string(r.episode[0]) + "'\nset xlabel 'step'\nset key outside right\nplot " + lines +
                  "\nset title 'Hidden units of the " + path +
                  " path at the newest window step'\nset ylabel 'unit'\nunset key\nset palette defined (-1 "
                  "'#2c7bb6', 0 'white', 1 '#d7191c')\n" +
                  fmt::format("set cbrange [{0}:{1}]\nset xrange [-0.5:{2}]\nset yrange [-0.5:{3}]\n", -big, big,
                              e0 - b0 - 0.5, h - 0.5) +
                  "plot 'hidden_units.dat' matrix with image\nunset multiplot\n");
    figures.push_back({"hidden_dynamics", "Hidden-state dynamics",
                       "The state variables over one episode (top) beside the hidden units of the " + path +
                           " path (bottom), step by step (fig. 7)."});
  }

  // ---- t-SNE and k-means (eq. 27, tables 6 and 8) ------------------------------------------------
  progress(fmt::format("t-SNE of {} states ({})", n,
                       o.tsne_method == "auto" ? (n <= 2000 ? "exact" : "Barnes-Hut") : o.tsne_method));
  TsneOptions to;
  to.perplexity = std::min(o.perplexity, (n - 1) / 3.0);
  to.method = o.tsne_method;
  to.iterations = o.tsne_iterations;
  to.seed = o.seed;
  Matrix z = states;  // t-SNE of the standardised states (as the PCA)
  for (int64_t j = 0; j < f; ++j) z.col(j) = (z.col(j).array() - sp.mean[j]) / sp.scale[j];
  const Tsne ts = tsne(z, to);
  progress("k-means clusters");
  const int k = static_cast<int>(std::min<int64_t>(o.clusters, n));
  const Matrix pc2 = sp.projections.leftCols(std::min<int64_t>(2, f));
  const KMeans kp = kmeans(pc2, k, o.seed), kt = kmeans(ts.embedding, k, o.seed);
  {
    Table tab{{"embedding", "cluster", "steps", "share", "action 1 share", "mean value"}, {}};
    for (const auto& v : vars) tab.header.push_back(v + " mean");
    for (const auto& v : vars) tab.header.push_back(v + " std");
    json j = {{"variables", vars}, {"k", k}, {"tsne", {{"method", ts.method}, {"perplexity", to.perplexity},
                                                        {"iterations", ts.iterations}, {"kl_divergence", ts.kl}}}};
    std::string cluster_sentences;
    for (const auto& [name, km] : {std::pair<std::string, const KMeans*>{"pca", &kp}, {"tsne", &kt}}) {
      const auto stats = cluster_stats(states, km->labels, k);
      json arr = json::array();
      for (const auto& s : stats) {
        double right = 0, value = 0;
        for (int64_t i = 0; i < n; ++i)
          if (km->labels[i] == s.cluster) {
            right += r.action[i] == 1;
            value += r.value[i];
          }
        const double size = std::max<double>(1.0, static_cast<double>(s.size));
        std::vector<std::string> row = {name == "pca" ? "PCA" : "t-SNE", std::to_string(s.cluster),
                                        std::to_string(s.size), num(s.size / static_cast<double>(n), 3),
                                        num(right / size, 3), num(value / size, 4)};
        for (double m : s.mean) row.push_back(num(m, 3));
        for (double sdv : s.std) row.push_back(num(sdv, 3));
        tab.rows.push_back(row);
        arr.push_back({{"cluster", s.cluster},
                       {"steps", s.size},
                       {"share", s.size / static_cast<double>(n)},
                       {"action1_share", right / size},
                       {"mean_value", value / size},
                       {"mean", s.mean},
                       {"std", s.std}});
        if (name == "tsne") {
          // The variable that most sets this cluster apart, in units of the overall spread.
          int64_t best = 0;
          double dev = -1;
          for (int64_t v = 0; v < f; ++v) {
            const double d = std::abs(s.mean[v] - sp.mean[v]) / sp.scale[v];
            if (d > dev) dev = d, best = v;
          }
          cluster_sentences += fmt::format(
              "cluster {} ({} of steps) stands out by {} {} (mean {:.3g} against {:.3g} overall) and pushes right "
              "in {} of its steps; ",
              s.cluster, pct(s.size / static_cast<double>(n)), s.mean[best] > sp.mean[best] ? "higher" : "lower",
              vars[best], s.mean[best], sp.mean[best], pct(right / size));
        }
      }
      j[name] = {{"clusters", arr}, {"inertia", km->inertia}};
    }
    out.tables("clusters", tab, j);
    html_tables["clusters"] = tab.html();
    if (cluster_sentences.size() > 2) cluster_sentences.resize(cluster_sentences.size() - 2);
    readings["clusters"] = fmt::format(
        "t-SNE ({}, perplexity {:.0f}, {} iterations) reached a KL divergence of {:.3f}. k-means with k = {} on the "
        "t-SNE map: {}.",
        ts.method == "exact" ? "exact" : "Barnes-Hut", to.perplexity, ts.iterations, ts.kl, k, cluster_sentences);
    for (const auto& [name, emb, km] :
         {std::tuple<std::string, const Matrix*, const KMeans*>{"pca", &pc2, &kp}, {"tsne", &ts.embedding, &kt}}) {
      std::string dat = "# x y cluster episode step\n";
      for (int64_t i = 0; i < n; ++i)
        dat += fmt::format("{} {} {} {} {}\n", (*emb)(i, 0), emb->cols() > 1 ? (*emb)(i, 1) : 0.0, km->labels[i],
                           r.episode[i], r.step[i]);
      out.write(name + "_clusters.dat", dat);
      std::string plot;
      for (int c = 0; c < k; ++c)
        plot += fmt::format("{}'{}_clusters.dat' using ($3=={} ? $1 : 1/0):2 with points pt 7 ps 0.4 lc {} title "
                            "'cluster {}'",
                            c ? ", " : "", name, c, c + 1, c);
      const bool is_pca = name == "pca";
      out.write(name + "_clusters.gp",
                png_header(name + "_clusters", 800, 650) +
                    (is_pca ? fmt::format("set xlabel 'PC1 ({})'\nset ylabel 'PC2 ({})'\nset title 'States on their "
                                          "first two principal components, coloured by k-means cluster'\n",
                                          pct(sp.explained_variance_ratio[0]),
                                          f > 1 ? pct(sp.explained_variance_ratio[1]) : "")
                            : fmt::format("set xlabel 't-SNE 1'\nset ylabel 't-SNE 2'\nset title 't-SNE of the states "
                                          "(KL {:.3f}), coloured by k-means cluster'\n",
                                          ts.kl)) +
                    "set key outside right\nplot " + plot + "\n");
      figures.push_back({name + "_clusters", is_pca ? "PCA of states" : "t-SNE of states",
                         is_pca ? "Every recorded state on the first two principal components, coloured by its k-means "
                                  "cluster (table: clusters, PCA rows)."
                                : "A t-SNE map of the states, coloured by k-means cluster (table: clusters, t-SNE "
                                  "rows)."});
    }
  }

  // ---- learning curve, when the run's metrics are beside the checkpoint ----------------------------
  const fs::path metrics = fs::path(checkpoint).parent_path() / "metrics.csv";
  if (fs::exists(metrics)) {
    std::ifstream in(metrics);
    std::string line;
    std::getline(in, line);
    std::vector<double> rewards;
    std::vector<int64_t> episodes;
    while (std::getline(in, line)) {
      std::stringstream ss(line);
      std::string ep, steps, reward;
      if (std::getline(ss, ep, ',') && std::getline(ss, steps, ',') && std::getline(ss, reward, ',')) {
        try {
          episodes.push_back(std::stoll(ep));
          rewards.push_back(std::stod(reward));
        } catch (const std::exception&) {
          break;  // not the metrics format: no curve
        }
      }
    }
    if (!rewards.empty()) {
      std::string dat = "# episode reward moving_average_20\n";
      double sum = 0;
      for (size_t i = 0; i < rewards.size(); ++i) {
        sum += rewards[i];
        if (i >= 20) sum -= rewards[i - 20];
        dat += fmt::format("{} {} {}\n", episodes[i], rewards[i], sum / std::min<size_t>(i + 1, 20));
      }
      out.write("learning_curve.dat", dat);
      out.write("learning_curve.gp", png_header("learning_curve") +
                                         "set xlabel 'training episode'\nset ylabel 'reward'\nset key bottom right\n"
                                         "set title 'Learning curve of the run'\nplot 'learning_curve.dat' using "
                                         "1:2 with points pt 7 ps 0.2 lc rgb '#aaaaaa' title 'episode', '' using 1:3 "
                                         "with lines lw 2 lc rgb '#d7191c' title '20-episode mean'\n");
      figures.push_back({"learning_curve", "Learning curve",
                         "Training rewards of the run that made the checkpoint (its metrics.csv)."});
      readings["learning"] = fmt::format("The run trained for {} episodes; its last 20 averaged {:.1f}.",
                                         rewards.size(), sum / std::min<size_t>(rewards.size(), 20));
    }
  }

  // ---- render, then the report -------------------------------------------------------------------
  progress(fmt::format("rendering {} figures", figures.size()));
  std::vector<std::string> scripts;
  for (const auto& fig : figures) scripts.push_back(fig.name + ".gp");
  result.unrendered = io::render_figures(o.out, scripts);
  if (!result.unrendered.empty()) result.render_hint = io::render_hint(o.out, result.unrendered);
  for (const auto& fig : figures)
    if (std::find(result.unrendered.begin(), result.unrendered.end(), fig.name + ".gp") == result.unrendered.end())
      out.written_.push_back(fig.name + ".png");

  auto section = [&](const std::string& key) {
    auto it = readings.find(key);
    return it == readings.end() ? std::string() : "<p class='reading'>" + html_escape(it->second) + "</p>\n";
  };
  auto figure_html = [&](const std::string& name) {
    for (const auto& fig : figures)
      if (fig.name == name) {
        const bool have = std::find(result.unrendered.begin(), result.unrendered.end(), name + ".gp") ==
                          result.unrendered.end();
        std::string s = "<figure>";
        s += have ? "<img src='" + name + ".png' alt='" + html_escape(fig.title) + "'>"
                  : "<p class='missing'>Not rendered: run <code>gnuplot " + name + ".gp</code> in this folder.</p>";
        return s + "<figcaption>" + html_escape(fig.caption) + " Data: <a href='" + name +
               ".gp'>" + name + ".gp</a>.</figcaption></figure>\n";
      }
    return std::string();
  };
  std::string html =
      "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'><title>exac explanation: " +
      html_escape(r.model_kind) +
      "</title>\n<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
      "h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}"
      "table{border-collapse:collapse;margin:1em 0;font-size:.9em}td,th{border:1px solid #ccc;padding:.25em .6em;"
      "text-align:right}th{background:#f4f4f4}td:first-child{text-align:left}img{max-width:100%}"
      ".reading{background:#f0f6ff;border-left:4px solid #2c7bb6;padding:.6em 1em}figcaption{color:#555;"
      "font-size:.9em}.missing{color:#a00}code{background:#f4f4f4;padding:0 .2em}</style></head><body>\n";
  html += "<h1>Why does this agent act as it does?</h1>\n<p>" + html_escape(checkpoint) + " — " +
          html_escape(r.model_kind) + (r.mode.empty() ? "" : " (mode " + html_escape(r.mode) + ")") + " on " +
          html_escape(r.env_name) + ". Made by exac " + kVersion + ". Every number below comes from the files in " +
          "this folder (<a href='steps.csv'>steps.csv</a> holds every recorded step).</p>\n";
  html += section("episodes") + section("learning") + figure_html("learning_curve");
  html += "<h2>Which inputs matter: saliency</h2>\n" + section("saliency") + figure_html("saliency_bars") +
          html_tables["saliency"] + figure_html("saliency_heatmap");
  if (readings.count("attention"))
    html += "<h2>Where the model looks: attention</h2>\n" + section("attention") + figure_html("attention");
  html += "<h2>The shape of the states: PCA</h2>\n" + section("pca") + html_tables["pca"] + figure_html("pca_clusters");
  if (readings.count("hidden_pca"))
    html += "<h2>What the memory holds: hidden states</h2>\n" + section("hidden_pca") + html_tables["hidden_pca"] +
            figure_html("hidden_pca") + figure_html("hidden_dynamics");
  html += "<h2>Kinds of situations: t-SNE and clusters</h2>\n" + section("clusters") + figure_html("tsne_clusters") +
          html_tables["clusters"];
  html += "<h2>Files</h2>\n<p>Tables as JSON, CSV and Markdown: saliency, pca, hidden_pca, clusters. Each figure's "
          "data (.dat) and gnuplot script (.gp) are beside its PNG.</p>\n</body></html>\n";
  out.write("report.html", html);
  for (const char* key : {"episodes", "learning", "saliency", "attention", "pca", "hidden_pca", "clusters"})
    if (readings.count(key)) result.readings.push_back(readings[key]);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  json summary = {{"checkpoint", checkpoint},    {"model", r.model_kind},       {"mode", r.mode},
                  {"env", r.env_name},           {"episodes", r.episode_rewards.size()},
                  {"steps", n},                  {"mean_reward", mean_reward}, {"episode_seed", o.record.seed},
                  {"seconds", result.seconds},   {"files", out.written_},     {"unrendered", result.unrendered},
                  {"readings", readings},        {"exac_version", kVersion}};
  out.write("explain.json", summary.dump(1) + "\n");
  result.written = out.written_;
  result.report = o.out + "/report.html";
  return result;
}

}  // namespace exac::explain
