#pragma once
// Figures: gnuplot scripts written next to their data, rendered when gnuplot
// is installed (Debian: gnuplot-nox). No LibTorch.
#include <string>
#include <vector>

namespace exac::io {

bool have_gnuplot();

// Runs each script (a file name in dir) with gnuplot from dir. Returns the
// scripts that failed; empty when all rendered. Without gnuplot, returns all.
std::vector<std::string> render_figures(const std::string& dir, const std::vector<std::string>& scripts);

// The line to print when figures were not rendered: how to render them.
std::string render_hint(const std::string& dir, const std::vector<std::string>& scripts);

}  // namespace exac::io
