#include "tools/compare_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "envs/rng.hpp"
#include "src/io/csv.hpp"
#include "src/io/figure_scripts.hpp"
#include "src/io/figures.hpp"
#include "src/io/files.hpp"
#include "src/stats/stats.hpp"
#include "tools/stats_output.hpp"

namespace exac::tools {
namespace {

using nlohmann::json;

double mean_of(const std::vector<double>& x) {
  return x.empty() ? NAN : std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(x.size());
}

json config_json(const ConfigResults& d) {
  json per_seed = json::array();
  for (size_t k = 0; k < d.rewards.size(); ++k)
    per_seed.push_back({{"seed", k},
                        {"mean", json_number(mean_of(d.rewards[k]))},
                        {"rewards", d.rewards[k]},
                        {"training_time_s", d.train_time[k]},
                        {"convergence_episode", d.convergence[k]},
                        {"training_rewards", d.curves[k]}});
  json summary = summary_json(stats::summarize(d.pooled));
  summary["convergence_episode"] = mean_of(d.convergence);
  summary["training_time_s"] = mean_of(d.train_time);
  summary["switches_per_100_episodes"] =
      d.switch_freq.empty() ? json(nullptr) : json_number(mean_of(d.switch_freq));
  summary["per_seed"] = per_seed;
  return summary;
}

// The per-config rows of Table 5 (md and csv).
void config_rows(const CompareSettings& s, const json& configs, Table5& t) {
  t.csv = "metric";
  for (const auto& l : s.labels) t.csv += "," + l;
  t.csv += "\n";
  t.md += "| metric";
  for (const auto& l : s.labels) t.md += " | " + l;
  t.md += " |\n| ---";
  for (size_t k = 0; k < s.labels.size(); ++k) t.md += " | ---";
  t.md += " |\n";
  const std::vector<std::pair<const char*, const char*>> rows = {
      {"max reward", "max"},
      {"mean reward", "mean"},
      {"std", "std"},
      {"skewness", "skewness"},
      {"kurtosis", "kurtosis"},
      {"convergence episode (mean over seeds)", "convergence_episode"},
      {"training time (s, mean over seeds)", "training_time_s"},
      {"mode switches per 100 episodes", "switches_per_100_episodes"}};
  for (const auto& [name, key] : rows) {
    t.md += std::string("| ") + name;
    t.csv += name;
    for (const auto& l : s.labels) {
      const auto& v = configs[l][key];
      const double x = v.is_null() ? NAN : v.get<double>();
      t.md += " | " + cell(x);
      t.csv += "," + (std::isfinite(x) ? fmt::format("{}", x) : std::string());
    }
    t.md += " |\n";
    t.csv += "\n";
  }
  t.md += "\n";
}

// The first config against config c: pooled tests, per-seed tests, and a bootstrap over seeds.
void pair_rows(const CompareSettings& s, const ConfigResults& a, const ConfigResults& b,
               const std::string& lb, envs::Rng& rng, Table5& t) {
  const std::string& la = s.labels[0];
  const auto pooled = stats::compare(a.pooled, b.pooled);
  std::vector<double> diffs;
  std::vector<stats::Comparison> seeds;
  json per_seed = json::array();
  for (size_t k = 0; k < a.rewards.size(); ++k) {
    seeds.push_back(stats::compare(a.rewards[k], b.rewards[k]));
    diffs.push_back(seeds.back().mean_difference);
    json row = comparison_json(seeds.back());
    row["seed"] = k;
    per_seed.push_back(row);
  }
  const auto ci = stats::bootstrap_mean_ci95(diffs, s.bootstrap, rng);
  json pair = comparison_json(pooled);
  pair["a"] = la;
  pair["b"] = lb;
  pair["mean_difference_ci95_over_seeds"] = {json_number(ci.low), json_number(ci.high)};
  pair["per_seed"] = per_seed;
  t.results["comparisons"].push_back(pair);
  t.md +=
      fmt::format("## {} against {} (pooled over seeds)\n\n| statistic | value |\n| --- | --- |\n", la, lb);
  t.md += fmt::format("| mean difference | {} |\n", cell(pooled.mean_difference));
  t.md += fmt::format("| 95% bootstrap CI of the mean difference across seeds | [{}, {}] |\n", cell(ci.low),
                      cell(ci.high));
  t.md += fmt::format("| relative improvement (%) | {} |\n", cell(pooled.relative_improvement_pct));
  t.md += fmt::format("| variance ratio | {} |\n", cell(pooled.variance_ratio));
  t.md += fmt::format("| Welch's t | {} (p = {}) |\n", cell(pooled.welch_t.statistic),
                      cell(pooled.welch_t.p_value));
  t.md += fmt::format("| Mann-Whitney U | {} (p = {}) |\n\n", cell(pooled.mann_whitney.statistic, 8),
                      cell(pooled.mann_whitney.p_value));
  t.md += "| seed | mean difference | Welch's p | Mann-Whitney p |\n| --- | --- | --- | --- |\n";
  for (size_t k = 0; k < seeds.size(); ++k)
    t.md += fmt::format("| {} | {} | {} | {} |\n", k, cell(seeds[k].mean_difference),
                        cell(seeds[k].welch_t.p_value), cell(seeds[k].mann_whitney.p_value));
  t.md += "\n";
  const std::vector<std::pair<const char*, double>> csv = {
      {"mean_difference", pooled.mean_difference},
      {"relative_improvement_pct", pooled.relative_improvement_pct},
      {"variance_ratio", pooled.variance_ratio},
      {"welch_t", pooled.welch_t.statistic},
      {"welch_p", pooled.welch_t.p_value},
      {"mann_whitney_u", pooled.mann_whitney.statistic},
      {"mann_whitney_p", pooled.mann_whitney.p_value},
      {"mean_difference_ci95_lo", ci.low},
      {"mean_difference_ci95_hi", ci.high}};
  for (const auto& [name, v] : csv) t.csv += fmt::format("{}_vs_{}_{},{}\n", la, lb, name, v);
}

}  // namespace

std::map<std::string, ConfigResults> read_compare_results(const std::vector<CompareRun>& runs,
                                                          int64_t train_episodes) {
  std::map<std::string, ConfigResults> data;
  for (const auto& r : runs) {
    auto& d = data[r.label];
    d.rewards.push_back(read_rewards(r.dir + "/eval.json"));
    d.pooled.insert(d.pooled.end(), d.rewards.back().begin(), d.rewards.back().end());
    const auto s = json::parse(io::read_file(r.dir + "/summary.json"));
    d.train_time.push_back(s.at("wall_s").get<double>());
    if (s.contains("switches_per_100_episodes")) d.switch_freq.push_back(s["switches_per_100_episodes"]);
    // Training stops at the first update after train_episodes episodes;
    // curves and convergence use exactly the first train_episodes.
    auto curve = io::read_csv_columns(r.dir + "/metrics.csv", {"reward"})[0];
    if (static_cast<int64_t>(curve.size()) > train_episodes) curve.resize(train_episodes);
    d.convergence.push_back(static_cast<double>(stats::convergence_episode(curve)));
    d.curves.push_back(curve);
  }
  return data;
}

Table5 table5(const CompareSettings& s, const std::map<std::string, ConfigResults>& data) {
  Table5 t;
  t.results = {
      {"env", s.env},
      {"seeds", s.seeds},
      {"train_episodes", s.train_episodes},
      {"eval_episodes", s.eval_episodes},
      {"eval_seed", s.eval_seed},
      {"convergence_definition",
       "first episode after which the 20-episode moving average of training reward stays within 5% of "
       "its final value"},
      {"configs", json::object()},
      {"comparisons", json::array()}};
  for (const auto& label : s.labels) t.results["configs"][label] = config_json(data.at(label));
  t.md = fmt::format(
      "# {} against {} on {}\n\n{} seeds x {} evaluation episodes each (greedy, seeds {}..{}), after {} "
      "training "
      "episodes.\n\n",
      s.labels[0], fmt::join(std::vector<std::string>(s.labels.begin() + 1, s.labels.end()), ", "), s.env,
      s.seeds, s.eval_episodes, s.eval_seed, s.eval_seed + s.eval_episodes - 1, s.train_episodes);
  config_rows(s, t.results["configs"], t);
  envs::Rng rng(12345);
  for (size_t c = 1; c < s.labels.size(); ++c)
    pair_rows(s, data.at(s.labels[0]), data.at(s.labels[c]), s.labels[c], rng, t);
  t.md +=
      "Statistics follow scipy.stats defaults (see the README): population std, biased skewness and excess "
      "kurtosis, Welch's two-sided t-test, Mann-Whitney U of the first config, two-sided, normal "
      "approximation "
      "with tie and continuity correction. Convergence episode: the first episode after which the 20-episode "
      "moving average of training reward stays within 5% of its final value. The confidence interval "
      "resamples "
      "seeds (with replacement) and averages their per-seed mean differences.\n";
  return t;
}

std::string write_compare_outputs(const std::string& dir, const CompareSettings& s, const Table5& t,
                                  const std::map<std::string, ConfigResults>& data) {
  io::write_file_atomic(dir + "/table.md", t.md);
  io::write_file_atomic(dir + "/table.csv", t.csv);
  io::write_file_atomic(dir + "/results.json", t.results.dump(1) + "\n");
  std::string curves, dists;
  for (size_t c = 0; c < s.labels.size(); ++c) {
    const auto& label = s.labels[c];
    const auto& d = data.at(label);
    size_t len = d.curves[0].size();
    for (const auto& cv : d.curves) len = std::min(len, cv.size());
    std::vector<std::vector<double>> ma;
    for (const auto& cv : d.curves) ma.push_back(stats::moving_average(cv, 20));
    std::string dat = "# episode mean min max (20-episode moving average over seeds)\n";
    for (size_t e = 0; e < len; ++e) {
      double sum = 0, lo = INFINITY, hi = -INFINITY;
      for (const auto& m : ma) {
        sum += m[e];
        lo = std::min(lo, m[e]);
        hi = std::max(hi, m[e]);
      }
      dat += fmt::format("{} {} {} {}\n", e + 1, sum / ma.size(), lo, hi);
    }
    io::write_file_atomic(dir + "/curve_" + label + ".dat", dat);
    std::map<int, int> bins;
    for (double v : d.pooled) ++bins[static_cast<int>(std::floor(v / 10.0))];
    std::string hist = "# bin_center count (bins of 10)\n";
    for (const auto& [bin, count] : bins) hist += fmt::format("{} {}\n", bin * 10 + 5, count);
    io::write_file_atomic(dir + "/rewards_" + label + ".dat", hist);
    curves += fmt::format(
        "{}'curve_{}.dat' using 1:3:4 with filledcurves lc {} fs transparent solid 0.2 notitle, '' using 1:2 "
        "with "
        "lines lw 2 lc {} title '{}'",
        c ? ", " : "", label, c + 1, c + 1, label);
    dists += fmt::format("{}'rewards_{}.dat' using 1:2:(10) with boxes lc {} title '{}'", c ? ", " : "",
                         label, c + 1, label);
  }
  io::write_file_atomic(dir + "/learning_curves.gp", io::figure_script("compare_curves", "learning_curves",
                                                                       900, 540, {{"plots", curves}}));
  io::write_file_atomic(
      dir + "/reward_distribution.gp",
      io::figure_script("compare_distribution", "reward_distribution", 900, 540, {{"plots", dists}}));
  const auto failed = io::render_figures(dir, {"learning_curves.gp", "reward_distribution.gp"});
  return failed.empty() ? std::string() : io::render_hint(dir, failed);
}

}  // namespace exac::tools
