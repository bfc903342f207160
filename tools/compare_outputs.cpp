// exac compare's figure files: the learning curves and reward distributions
// of every config, their gnuplot scripts, and table.md, table.csv and
// results.json beside them (tools/compare_report.hpp).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "src/io/figure_scripts.hpp"
#include "src/io/figures.hpp"
#include "src/io/files.hpp"
#include "src/stats/stats.hpp"
#include "tools/compare_report.hpp"

namespace exac::tools {
namespace {

// The gnuplot script of compare_curves.png (io::figure_script fills its {{key}} values).
constexpr const char* kCompareCurvesFigure = R"(set xlabel '{{xlabel}}'
set ylabel 'reward (20-episode moving average)'
set key below
set title 'Learning curves: mean and min-max band over seeds'
plot {{plots}}
)";

// The gnuplot script of compare_distribution.png (io::figure_script fills its {{key}} values).
constexpr const char* kCompareDistributionFigure = R"(set xlabel 'evaluation reward'
set ylabel 'episodes'
set style fill transparent solid 0.4
set title 'Evaluation rewards, pooled over seeds'
plot {{plots}}
)";

// The gnuplot script of performance_profile.png (io::figure_script fills its {{key}} values).
constexpr const char* kProfileFigure = R"(set xlabel 'mean evaluation reward of a run (tau)'
set ylabel 'share of seeds above tau'
set yrange [0:1.05]
set key below
set title 'Performance profile over seeds, with pointwise 95% bootstrap bands'
plot {{plots}}
)";

// The 20-episode moving average of training reward per episode: mean, min and max over seeds.
std::string curve_over_episodes(const ConfigResults& d) {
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
  return dat;
}

// The same over env steps, on 100 points of the budget: at each, every seed's
// mean reward of its last 20 episodes ended by then; points before every seed
// has ended an episode are left out.
std::string curve_over_steps(const ConfigResults& d, int64_t budget) {
  constexpr int kPoints = 100;
  std::string dat = "# env_steps mean min max (mean of the last 20 episodes ended by then; over seeds)\n";
  std::vector<size_t> ended(d.curves.size(), 0);
  for (int p = 1; p <= kPoints; ++p) {
    const double at = static_cast<double>(budget) * p / kPoints;
    double sum = 0, lo = INFINITY, hi = -INFINITY;
    bool all = true;
    for (size_t k = 0; k < d.curves.size(); ++k) {
      while (ended[k] < d.curve_steps[k].size() && d.curve_steps[k][ended[k]] <= at) ++ended[k];
      if (ended[k] == 0) {
        all = false;
        continue;
      }
      const size_t from = ended[k] > 20 ? ended[k] - 20 : 0;
      const double m = stats::mean(std::vector<double>(d.curves[k].begin() + static_cast<std::ptrdiff_t>(from),
                                                   d.curves[k].begin() + static_cast<std::ptrdiff_t>(ended[k])));
      sum += m;
      lo = std::min(lo, m);
      hi = std::max(hi, m);
    }
    if (all) dat += fmt::format("{} {} {} {}\n", static_cast<int64_t>(at), sum / d.curves.size(), lo, hi);
  }
  return dat;
}

}  // namespace

std::string write_compare_outputs(const std::string& dir, const CompareSettings& s, const Table5& t,
                                  const std::map<std::string, ConfigResults>& data) {
  io::write_file_atomic(dir + "/table.md", t.md);
  io::write_file_atomic(dir + "/table.csv", t.csv);
  io::write_file_atomic(dir + "/results.json", t.results.dump(1) + "\n");
  std::string curves, dists;
  for (size_t c = 0; c < s.labels.size(); ++c) {
    const auto& label = s.labels[c];
    const auto& d = data.at(label);
    const std::string dat = s.train_steps > 0 ? curve_over_steps(d, s.train_steps) : curve_over_episodes(d);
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
  // The performance profile from results.json (tools/compare_report.cpp computes it).
  const auto& profile = t.results.at("performance_profile");
  std::string profiles;
  for (size_t c = 0; c < s.labels.size(); ++c) {
    const auto& p = profile["configs"][s.labels[c]];
    const bool band = p.contains("ci95_low");
    std::string dat =
        "# tau share_above ci95_low ci95_high (share of seeds whose mean reward is above tau)\n";
    for (size_t k = 0; k < profile["taus"].size(); ++k) {
      const double share = p["share_above"][k];
      dat += fmt::format("{} {} {} {}\n", profile["taus"][k].get<double>(), share,
                         band ? p["ci95_low"][k].get<double>() : share,
                         band ? p["ci95_high"][k].get<double>() : share);
    }
    io::write_file_atomic(dir + "/profile_" + s.labels[c] + ".dat", dat);
    profiles += fmt::format(
        "{}'profile_{}.dat' using 1:3:4 with filledcurves lc {} fs transparent solid 0.2 notitle, '' using "
        "1:2 "
        "with lines lw 2 lc {} title '{}'",
        c ? ", " : "", s.labels[c], c + 1, c + 1, s.labels[c]);
  }
  io::write_file_atomic(
      dir + "/performance_profile.gp",
      io::figure_script(kProfileFigure, "performance_profile", 900, 540, {{"plots", profiles}}));
  io::write_file_atomic(dir + "/learning_curves.gp",
                        io::figure_script(kCompareCurvesFigure, "learning_curves", 900, 540,
                                          {{"plots", curves},
                                           {"xlabel", s.train_steps > 0 ? "env steps" : "training episode"}}));
  io::write_file_atomic(
      dir + "/reward_distribution.gp",
      io::figure_script(kCompareDistributionFigure, "reward_distribution", 900, 540, {{"plots", dists}}));
  const auto failed =
      io::render_figures(dir, {"learning_curves.gp", "reward_distribution.gp", "performance_profile.gp"});
  return failed.empty() ? std::string() : io::render_hint(dir, failed);
}

}  // namespace exac::tools
