// The learning curve of the run that made the checkpoint (its metrics.csv).
#include <fmt/format.h>

#include <filesystem>

#include "src/explain/report_parts.hpp"
#include "src/io/csv.hpp"
#include "src/io/figure_scripts.hpp"
#include "src/stats/stats.hpp"
#include "src/io/run_files.hpp"

namespace exac::explain {
namespace {

// The gnuplot script of learning_curve.png (io::figure_script fills its {{key}} values).
constexpr const char* kLearningCurveFigure = R"(set xlabel 'training episode'
set ylabel 'reward'
set key bottom right
set title 'Learning curve of the run'
plot 'learning_curve.dat' using 1:2 with points pt 7 ps 0.2 lc rgb '#aaaaaa' title 'episode', '' using 1:3 with lines lw 2 lc rgb '#d7191c' title '20-episode mean'
)";

}  // namespace

Section learning_section(const std::string& checkpoint, Output& out) {
  const std::filesystem::path metrics = std::filesystem::path(checkpoint).parent_path() / io::run_files::kMetrics;
  if (!std::filesystem::exists(metrics)) return {};
  const auto cols = io::read_csv_columns(metrics.string(), {"episode", "reward"}, /*stop_at_bad_row=*/true);
  const auto& episodes = cols[0];
  const auto& rewards = cols[1];
  if (rewards.empty()) return {};
  const auto mean20 = stats::moving_average(rewards, 20);
  std::string dat = "# episode reward moving_average_20\n";
  for (size_t i = 0; i < rewards.size(); ++i)
    dat += fmt::format("{} {} {}\n", static_cast<int64_t>(episodes[i]), rewards[i], mean20[i]);
  out.write("learning_curve.dat", dat);
  out.write("learning_curve.gp", io::figure_script(kLearningCurveFigure, "learning_curve", 900, 500));
  Section s{"learning", "", "", {}, "", {"learning_curve"}};
  s.figures.push_back({"learning_curve",
                       "Learning curve",
                       "Training rewards of the run that made the checkpoint (its metrics.csv).",
                       {"learning_curve.dat"}});
  s.reading = fmt::format("The run trained for {} episodes; its last 20 averaged {:.4g}.", rewards.size(),
                          mean20.back());
  return s;
}

}  // namespace exac::explain
