#pragma once
// Reading evaluation files and writing statistics, shared by `exac stats`
// and `exac compare` so that both print and serialise them the same way.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "src/io/table.hpp"
#include "src/stats/stats.hpp"

namespace exac::tools {

// The "rewards" array of an `exac evaluate --json` file. Throws
// std::runtime_error with one line naming the path and the problem.
std::vector<double> read_rewards(const std::string& path);
// The same from the file's text; path only names it in messages.
std::vector<double> parse_rewards(const std::string& text, const std::string& path);

nlohmann::json json_number(double v);                  // null where not finite (JSON has no NaN)
nlohmann::json summary_json(const stats::Summary& s);  // n, mean, std, min, max, skewness, kurtosis
nlohmann::json test_json(const stats::TestResult& t);  // statistic, p_value
// mean_difference, relative_improvement_pct, variance_ratio, welch_t, mann_whitney_u
nlohmann::json comparison_json(const stats::Comparison& c);
using io::num;  // a table cell: %g with 4 significant digits, "n/a" where not finite

}  // namespace exac::tools
