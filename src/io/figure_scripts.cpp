#include "src/io/figure_scripts.hpp"

#include <fmt/format.h>

#include <stdexcept>

namespace exac::io {
namespace {

// kind -> script body. Placeholders: {{key}}.
const std::map<std::string, std::string>& templates() {
  static const std::map<std::string, std::string> t = {
      {"saliency_bars", R"(set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set ylabel 'share of saliency'
set yrange [0:*]
set key below
set grid ytics
set title 'Saliency per state variable (eq. 25): |gradient| and integrated gradients'
plot 'saliency_bars.dat' using 2:xtic(1) title 'policy, gradient', '' using 3 title 'value, gradient', '' using 4 title 'policy, integrated gradients', '' using 5 title 'value, integrated gradients'
)"},
      {"saliency_heatmap", R"(set title 'Policy saliency over the window'
set xtics ({{xtics}})
set ylabel 'window step (0 oldest, {{newest}} newest)'
set ytics 1
set xrange [-0.5:{{xmax}}]
set yrange [-0.5:{{ymax}}]
set cblabel 'mean |gradient|'
set palette defined (0 'white', 1 '#fdae61', 2 '#d7191c')
unset key
plot 'saliency_heatmap.dat' matrix with image
)"},
      {"attention", R"(set multiplot layout 1,2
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
)"},
      {"hidden_pca", R"(set multiplot layout {{rows}},1
set xlabel 'step of episode {{episode}}'
set ylabel 'projection'
{{plots}}unset multiplot
)"},
      {"hidden_dynamics", R"(set multiplot layout 2,1
set title 'State variables (normalised, as the model saw them), episode {{episode}}'
set xlabel 'step'
set key outside right
plot {{lines}}
set title 'Hidden units of the {{path}} path at the newest window step'
set ylabel 'unit'
unset key
set palette defined (-1 '#2c7bb6', 0 'white', 1 '#d7191c')
set cbrange [{{low}}:{{high}}]
set xrange [-0.5:{{xmax}}]
set yrange [-0.5:{{ymax}}]
plot 'hidden_units.dat' matrix with image
unset multiplot
)"},
      {"clusters", R"({{labels}}set key outside right
plot {{plots}}
)"},
      {"learning_curve", R"(set xlabel 'training episode'
set ylabel 'reward'
set key bottom right
set title 'Learning curve of the run'
plot 'learning_curve.dat' using 1:2 with points pt 7 ps 0.2 lc rgb '#aaaaaa' title 'episode', '' using 1:3 with lines lw 2 lc rgb '#d7191c' title '20-episode mean'
)"},
      {"compare_curves", R"(set xlabel '{{xlabel}}'
set ylabel 'reward (20-episode moving average)'
set key below
set title 'Learning curves: mean and min-max band over seeds'
plot {{plots}}
)"},
      {"checks", R"(set multiplot layout 1,2
set title 'Deletion: top-k inputs replaced by their mean'
set xlabel 'k (inputs replaced, of {{inputs}})'
set ylabel 'share of steps whose greedy action changes'
set yrange [0:1]
set key bottom right
set grid
plot {{deletion}}
set title 'Model randomisation, cascading from the heads down'
set xlabel 'cascade stage (layers in the table)'
set ylabel 'rank correlation with the trained map'
set yrange [-0.2:1]
set xtics 1
plot {{randomisation}}
unset multiplot
)"},
      {"compare_distribution", R"(set xlabel 'evaluation reward'
set ylabel 'episodes'
set style fill transparent solid 0.4
set title 'Evaluation rewards, pooled over seeds'
plot {{plots}}
)"},
  };
  return t;
}

}  // namespace

std::string figure_script(const std::string& kind, const std::string& name, int width, int height,
                          const std::map<std::string, std::string>& values) {
  const auto it = templates().find(kind);
  if (it == templates().end()) throw std::logic_error("no figure template '" + kind + "'");
  std::string body = it->second, out;
  for (size_t at = 0;;) {
    const size_t open = body.find("{{", at);
    if (open == std::string::npos) {
      out += body.substr(at);
      break;
    }
    const size_t close = body.find("}}", open);
    const std::string key = body.substr(open + 2, close - open - 2);
    const auto v = values.find(key);
    if (v == values.end()) throw std::logic_error("figure template '" + kind + "' needs a value for " + key);
    out += body.substr(at, open - at) + v->second;
    at = close + 2;
  }
  return fmt::format("set terminal pngcairo noenhanced size {},{} font ',10'\nset output '{}.png'\n", width,
                     height, name) +
         out;
}

}  // namespace exac::io
