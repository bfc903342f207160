#include "src/io/figure_scripts.hpp"

#include <fmt/format.h>

#include <stdexcept>

namespace exac::io {

std::string figure_script(const char* body_template, const std::string& name, int width, int height,
                          const std::map<std::string, std::string>& values) {
  const std::string body = body_template;
  std::string out;
  for (size_t at = 0;;) {
    const size_t open = body.find("{{", at);
    if (open == std::string::npos) {
      out += body.substr(at);
      break;
    }
    const size_t close = body.find("}}", open);
    const std::string key = body.substr(open + 2, close - open - 2);
    const auto v = values.find(key);
    if (v == values.end()) throw std::logic_error("the figure script of " + name + " needs a value for " + key);
    out += body.substr(at, open - at) + v->second;
    at = close + 2;
  }
  return fmt::format("set terminal pngcairo noenhanced size {},{} font ',10'\nset output '{}.png'\n", width,
                     height, name) +
         out;
}

}  // namespace exac::io
