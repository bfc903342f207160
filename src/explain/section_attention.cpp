// Report section "Where the model looks": temporal and feature attention (eq. 17-18).
#include <fmt/format.h>

#include <algorithm>

#include "src/explain/report_parts.hpp"
#include "src/io/figure_scripts.hpp"

namespace exac::explain {
namespace {

// The gnuplot script of attention.png (io::figure_script fills its {{key}} values).
constexpr const char* kAttentionFigure = R"(set multiplot layout 1,2
set key below
set title 'Temporal attention (mean over steps)'
set xlabel 'window step (0 oldest)'
set ylabel 'weight'
set yrange [0:*]
set style fill solid 0.7
set boxwidth 0.4
set xrange [-0.6:{{xmax}}]
set xtics 1
plot 'attention_temporal.dat' using ($1-0.2):2 with boxes title 'actor', '' using ($1+0.2):3 with boxes title 'critic'
set title 'Actor feature attention over episode {{episode}}'
set xlabel 'step'
set xtics autofreq
set yrange [0:1.05]
set xrange [*:*]
plot {{plots}}
unset multiplot
)";

}  // namespace

Section attention_section(const Recording& r, Output& out) {
  if (r.actor_temporal.empty()) return {};
  Section s{"attention", "Where the model looks: attention", "", {}, "", {"attention"}};
  const int64_t n = r.steps, t = r.window, f = r.features;
  const auto& vars = r.variables;
  const auto [b0, e0] = first_episode(r);
  std::vector<double> at(t, 0.0), ct(t, 0.0), af(f, 0.0);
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
  out.write("attention.gp", io::figure_script(kAttentionFigure, "attention", 1100, 450,
                                              {{"xmax", fmt::format("{}", t - 0.4)},
                                               {"episode", std::to_string(r.episode[0])},
                                               {"plots", plots}}));
  s.figures.push_back(
      {"attention",
       "Attention",
       "Left: the actor's and the critic's temporal attention per window position, averaged over "
       "all steps (eq. 17). Right: the actor's feature attention over one episode.",
       {"attention_temporal.dat", "attention_feature.dat"}});
  s.reading = fmt::format("The actor puts {} of its temporal attention on the newest step (the critic {}); {}.",
                          pct(at[t - 1]), pct(ct[t - 1]), feature_attention_phrase(vars, af));
  return s;
}

}  // namespace exac::explain
