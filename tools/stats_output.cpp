#include "tools/stats_output.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

#include "src/io/files.hpp"

namespace exac::tools {

std::vector<double> read_rewards(const std::string& path) { return parse_rewards(io::read_file(path), path); }

std::vector<double> parse_rewards(const std::string& text, const std::string& path) {
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    throw std::runtime_error("'" + path + "' is empty");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error&) {
    throw std::runtime_error("'" + path + "' is not JSON (expected the output of exac evaluate --json)");
  } catch (const nlohmann::json::out_of_range&) {
    throw std::runtime_error("'" + path + "' holds a number too large for a double");
  }
  if (!j.is_object() || !j.contains("rewards") || !j["rewards"].is_array())
    throw std::runtime_error("'" + path +
                             "' has no \"rewards\" array (expected the output of exac evaluate --json)");
  std::vector<double> out;
  for (const auto& v : j["rewards"]) {
    if (!v.is_number()) throw std::runtime_error("'" + path + "': \"rewards\" must hold numbers only");
    if (!std::isfinite(v.get<double>())) throw std::runtime_error("'" + path + "': \"rewards\" holds a non-finite number");
    out.push_back(v.get<double>());
  }
  if (out.empty()) throw std::runtime_error("'" + path + "': \"rewards\" is empty");
  return out;
}

nlohmann::json json_number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

nlohmann::json summary_json(const stats::Summary& s) {
  return {{"n", s.n},
          {"mean", json_number(s.mean)},
          {"std", json_number(s.std)},
          {"min", json_number(s.min)},
          {"max", json_number(s.max)},
          {"skewness", json_number(s.skewness)},
          {"kurtosis", json_number(s.kurtosis)}};
}

nlohmann::json test_json(const stats::TestResult& t) {
  return {{"statistic", json_number(t.statistic)}, {"p_value", json_number(t.p_value)}};
}

nlohmann::json comparison_json(const stats::Comparison& c) {
  return {{"mean_difference", json_number(c.mean_difference)},
          {"relative_improvement_pct", json_number(c.relative_improvement_pct)},
          {"variance_ratio", json_number(c.variance_ratio)},
          {"welch_t", test_json(c.welch_t)},
          {"mann_whitney_u", test_json(c.mann_whitney)}};
}

}  // namespace exac::tools
