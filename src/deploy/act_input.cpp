#include "src/deploy/act_input.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "src/io/printable.hpp"

namespace exac::deploy {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

bool parse_observation(const std::string& line, int64_t size, std::vector<float>& out, std::string& error) {
  std::vector<double> values;
  if (line.empty()) {
    error = "an empty line is not an observation";
    return false;
  }
  // strtod stops at a NUL, so "0.1\0" "0.2" would read as 0.1: a line with one is not text.
  if (line.find('\0') != std::string::npos) {
    error = fmt::format("a NUL byte at column {}", line.find('\0') + 1);
    return false;
  }
  if (line.front() == '[') {
    try {
      const auto j = nlohmann::json::parse(line);
      for (const auto& v : j) {
        if (!v.is_number()) {
          error = "JSON array must hold numbers only";
          return false;
        }
        values.push_back(v.get<double>());
      }
    } catch (const nlohmann::json::exception&) {
      error = "not a valid JSON array";
      return false;
    }
  } else {
    std::string token;
    std::string normalized = line;
    for (char& c : normalized)
      if (c == ',' || c == '\t') c = ' ';
    std::istringstream tokens(normalized);
    while (tokens >> token) {
      char* end = nullptr;
      const double v = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0') {
        error = "'" + io::printable(token) + "' is not a number";
        return false;
      }
      values.push_back(v);
    }
  }
  if (static_cast<int64_t>(values.size()) != size) {
    error = fmt::format("expected {} numbers, got {}", size, values.size());
    return false;
  }
  out.clear();
  for (double v : values) {
    const auto f = static_cast<float>(v);
    if (!std::isfinite(v) || !std::isfinite(f)) {  // 1e300 is a finite double but an infinite float32
      error = "values must be finite float32 numbers (|x| <= 3.4e38)";
      return false;
    }
    out.push_back(f);
  }
  return true;
}

}  // namespace exac::deploy
