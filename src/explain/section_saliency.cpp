// Report section "Which inputs matter": saliency per variable (eq. 25) and over the window.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "src/explain/report_parts.hpp"
#include "src/io/figure_scripts.hpp"

namespace exac::explain {
namespace {

// The gnuplot script of saliency_bars.png (io::figure_script fills its {{key}} values).
constexpr const char* kSaliencyBarsFigure = R"(set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set ylabel 'share of saliency'
set yrange [0:*]
set key below
set grid ytics
set title 'Saliency per state variable (eq. 25): |gradient| and integrated gradients'
plot 'saliency_bars.dat' using 2:xtic(1) title 'policy, gradient', '' using 3 title 'value, gradient', '' using 4 title 'policy, integrated gradients', '' using 5 title 'value, integrated gradients'
)";

// The gnuplot script of saliency_heatmap.png (io::figure_script fills its {{key}} values).
constexpr const char* kSaliencyHeatmapFigure = R"(set title 'Policy saliency over the window'
set xtics ({{xtics}})
set ylabel 'window step (0 oldest, {{newest}} newest)'
set ytics 1
set xrange [-0.5:{{xmax}}]
set yrange [-0.5:{{ymax}}]
set cblabel 'mean |gradient|'
set palette defined (0 'white', 1 '#fdae61', 2 '#d7191c')
unset key
plot 'saliency_heatmap.dat' matrix with image
)";

// The gnuplot script of saliency_lag.png (io::figure_script fills its {{key}} values).
constexpr const char* kSaliencyLagFigure = R"(set title 'How far back the decisions look'
set xlabel 'lag (steps before the newest observation, {{span}})'
set ylabel 'share of the policy saliency'
set yrange [0:*]
set xrange [-0.5:{{xmax}}]
set grid
set style fill solid 0.8 border -1
set boxwidth 0.8
set arrow from {{median}}, graph 0 to {{median}}, graph 1 nohead dashtype 2 lc rgb '#2b83ba'
set arrow from {{p90}}, graph 0 to {{p90}}, graph 1 nohead dashtype 3 lc rgb '#d7191c'
unset key
plot 'saliency_lag.dat' using 1:2 with boxes lc rgb '#fdae61'
)";

using nlohmann::json;

// The lag profile of the policy's gradient saliency: figure, reading, JSON.
json lag_figure(const Recording& r, Section& s, Output& out) {
  const auto& saliency = r.grad_policy.empty() ? r.ig_policy : r.grad_policy;
  const auto lag = lag_profile(saliency, r.steps, r.window, r.features);
  const bool carried = r.state_size > 0;
  std::string dat = "# lag (0: newest observation) share_of_policy_saliency\n";
  for (int64_t k = 0; k < r.window; ++k) dat += fmt::format("{} {}\n", k, lag.mass[k]);
  out.write("saliency_lag.dat", dat);
  out.write(
      "saliency_lag.gp",
      io::figure_script(kSaliencyLagFigure, "saliency_lag", 800, 420,
                        {{"span", carried ? fmt::format("horizon {}, through the carried state", r.window)
                                          : fmt::format("window of {}", r.window)},
                         {"xmax", fmt::format("{}", r.window - 0.5)},
                         {"median", std::to_string(lag.median)},
                         {"p90", std::to_string(lag.p90)}}));
  s.figures.push_back(
      {"saliency_lag",
       "How far back the decisions look",
       carried ? "Share of the policy's saliency at each lag: the gradient of " + policy_target(r) +
                     " with respect to each of the last observations, reaching back through the "
                     "state the GRU carries; dashed lines: the lags within which half and 90% of it lie."
               : "Share of the policy's saliency at each lag of the window (0: the newest observation); "
                 "dashed lines: the lags within which half and 90% of it lie.",
       {"saliency_lag.dat"}});
  s.reading += fmt::format(" Half of the policy's saliency lies {} and 90% {}{}.", newest_span(lag.median),
                           newest_span(lag.p90),
                           carried ? fmt::format(" (horizon {}, through the carried state)", r.window)
                                   : fmt::format(" (of a window of {})", r.window));
  json j = lag_json(r, saliency);
  j["method"] = r.grad_policy.empty() ? "integrated_gradients" : "gradient";
  return j;
}

// Mean |gradient| of the policy per window step and variable: [T * F], row k = step k.
std::vector<double> window_heat(const Recording& r) {
  const int64_t n = r.steps, tf = r.window * r.features;
  std::vector<double> heat(tf, 0.0);
  for (int64_t i = 0; i < n; ++i)
    for (int64_t k = 0; k < tf; ++k) heat[k] += std::abs(r.grad_policy[i * tf + k]) / n;
  return heat;
}

void heatmap_figure(const Recording& r, Section& s, Output& out) {
  const int64_t t = r.window, f = r.features;
  const auto heat = window_heat(r);
  std::string hm = std::string("# rows: window step (0 oldest), columns: variables; mean |d ") +
                   (r.continuous ? "mean" : "log pi(a*)") + " / d input|\n";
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
  for (int64_t j = 0; j < f; ++j) xt += fmt::format("{}'{}' {}", j ? ", " : "", r.variables[j], j);
  out.write("saliency_heatmap.gp", io::figure_script(kSaliencyHeatmapFigure, "saliency_heatmap", 800, 520,
                                                     {{"xtics", xt},
                                                      {"newest", std::to_string(t - 1)},
                                                      {"xmax", fmt::format("{}", f - 0.5)},
                                                      {"ymax", fmt::format("{}", t - 0.5)}}));
  s.figures.push_back({"saliency_heatmap",
                       "Saliency over the window",
                       "Mean absolute gradient of " + policy_target(r) +
                           " with respect to each input of the window: which past steps and which variables "
                           "the decision reads.",
                       {"saliency_heatmap.dat"}});
  if (t > 1)
    s.reading += fmt::format(
        " {} of the policy's gradient falls on the newest observation, {} on the {} earlier ones{}.",
        pct(newest / std::max(total, 1e-300)), pct(1 - newest / std::max(total, 1e-300)), t - 1,
        r.state_size > 0 ? " (of the horizon, through the carried state)" : "");
}

}  // namespace

// src/explain/report.hpp
std::string newest_span(int64_t lag) {
  return lag == 0 ? "on the newest observation" : fmt::format("within the newest {} observations", lag + 1);
}

json lag_json(const Recording& r, const std::vector<float>& saliency) {
  const auto lag = lag_profile(saliency, r.steps, r.window, r.features);
  return {{"memory", r.state_size > 0 ? "carried" : "window"},
          {"horizon", r.window},
          {"mass", lag.mass},
          {"median", lag.median},
          {"p90", lag.p90}};
}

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

Section saliency_section(const Recording& r, const ExplainOptions& o, Output& out) {
  Section s{"saliency", "Which inputs matter: saliency",
            "",         {},
            "",         {"saliency_bars", "#table", "saliency_heatmap", "saliency_lag"}};
  const auto& vars = r.variables;
  const auto sal = saliency_table(r);
  Table tab{{"variable", "policy (gradient)", "value (gradient)", "policy (integrated gradients)",
             "value (integrated gradients)"},
            {}};
  std::vector<double> gp, gv, ip, iv;
  std::string dat = "# variable policy_grad value_grad policy_ig value_ig (shares)\n";
  for (const auto& row : sal) {
    tab.rows.push_back({row.variable, num(row.grad_policy, 3), num(row.grad_value, 3), num(row.ig_policy, 3),
                        num(row.ig_value, 3)});
    gp.push_back(row.grad_policy);
    gv.push_back(row.grad_value);
    ip.push_back(row.ig_policy);
    iv.push_back(row.ig_value);
    dat += fmt::format("{} {} {} {} {}\n", row.variable, row.grad_policy, row.grad_value, row.ig_policy,
                       row.ig_value);
  }
  json j = {{"variables", vars},
            {"method_notes",
             "shares of |saliency| summed over window steps, averaged over steps; each column sums to 1"},
            {"gradient", {{"policy", gp}, {"value", gv}}},
            {"integrated_gradients",
             {{"policy", ip},
              {"value", iv},
              {"steps", o.record.ig_steps},
              {"baseline",
               r.state_size > 0 ? "zero horizon window, the same carried state before it" : "zero window"}}}};
  out.write("saliency_bars.dat", dat);
  out.write("saliency_bars.gp", io::figure_script(kSaliencyBarsFigure, "saliency_bars", 900, 500));
  s.figures.push_back(
      {"saliency_bars",
       "Saliency per variable",
       "Share of each state variable in the saliency of " + policy_target(r) +
           " (policy) and of the value, by the absolute gradient and by integrated gradients.",
       {"saliency_bars.dat"}});
  const auto top = std::max_element(gp.begin(), gp.end()) - gp.begin();
  s.reading = fmt::format(
      "{} carries {} of the policy's saliency (integrated gradients: {}); the value depends most on {} ({}).",
      vars[top], pct(gp[top]), pct(ip[top]), argmax_name(vars, gv),
      pct(*std::max_element(gv.begin(), gv.end())));
  heatmap_figure(r, s, out);  // the readings of the figures follow the table's
  if (r.window > 1 && !(r.grad_policy.empty() && r.ig_policy.empty())) j["lag"] = lag_figure(r, s, out);
  out.tables("saliency", tab, j);
  s.table_html = tab.html();
  return s;
}

}  // namespace exac::explain
