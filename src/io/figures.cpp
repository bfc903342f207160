#include "src/io/figures.hpp"

#include <cstdlib>

namespace exac::io {
namespace {
std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}
}  // namespace

bool have_gnuplot() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

std::vector<std::string> render_figures(const std::string& dir, const std::vector<std::string>& scripts) {
  if (!have_gnuplot()) return scripts;
  std::vector<std::string> failed;
  for (const auto& gp : scripts)
    if (std::system(("cd " + quoted(dir) + " && gnuplot " + quoted(gp) + " 2>/dev/null").c_str()) != 0)
      failed.push_back(gp);
  return failed;
}

std::string render_hint(const std::string& dir, const std::vector<std::string>& scripts) {
  std::string list;
  for (const auto& s : scripts) list += " " + s;
  if (!have_gnuplot())
    return "gnuplot is not installed, so the figures' data and scripts were written without images: render "
           "them with `cd " + dir + " && gnuplot" + list + "` (Debian: apt-get install gnuplot-nox)";
  return "gnuplot could not render" + list + " in " + dir + " (run them there by hand to see why)";
}

}  // namespace exac::io
