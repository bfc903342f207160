#include "tools/rollout_input.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "src/io/config.hpp"
#include "src/io/printable.hpp"

namespace exac::tools {

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::string item;
  for (char ch : text) {
    if (ch == ',' || ch == '\n' || ch == '\r' || ch == ' ' || ch == '\t') {
      if (!item.empty()) out.push_back(item);
      item.clear();
    } else {
      item += ch;
    }
  }
  if (!item.empty()) out.push_back(item);
  return out;
}

std::vector<int> parse_action_list(const std::string& text, int num_actions, const std::string& origin) {
  std::vector<int> actions;
  const auto items = split_list(text);
  for (size_t k = 0; k < items.size(); ++k) {
    const std::string& item = items[k];
    // Decimal digits only (no sign, no spaces), at most 9 of them: no overflow before the range check.
    const bool digits = !item.empty() && item.size() <= 9 &&
                        std::all_of(item.begin(), item.end(), [](char c) { return c >= '0' && c <= '9'; });
    const int value = digits ? std::stoi(item) : -1;
    if (value < 0 || value >= num_actions) {
      throw io::UsageError(fmt::format("--actions: action {} is '{}', expected an integer in [0, {}]{}", k + 1,
                                       io::printable(item), num_actions - 1, origin));
    }
    actions.push_back(value);
  }
  if (actions.empty()) throw io::UsageError("--actions: no actions given" + origin);
  return actions;
}

std::vector<double> parse_action_values(const std::string& text, int size, const std::string& origin) {
  std::vector<double> values;
  const auto items = split_list(text);
  for (size_t k = 0; k < items.size(); ++k) {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(items[k].c_str(), &end);
    if (items[k].empty() || *end != '\0' || !std::isfinite(v))
      throw io::UsageError(fmt::format("--actions: value {} is '{}', expected a finite number{}", k + 1,
                                       io::printable(items[k]), origin));
    values.push_back(v);
  }
  if (values.empty()) throw io::UsageError("--actions: no actions given" + origin);
  if (values.size() % static_cast<size_t>(size) != 0)
    throw io::UsageError(fmt::format("--actions: {} values do not make whole actions of {} values each{}",
                                     values.size(), size, origin));
  return values;
}

std::vector<double> parse_initial_state(const std::string& text, const std::vector<std::string>& names,
                                        const std::string& env_name) {
  const auto items = split_list(text);
  std::string expected;
  for (size_t k = 0; k < names.size(); ++k) expected += (k ? "," : "") + names[k];
  if (items.size() != names.size())
    throw io::UsageError(
        fmt::format("--init: expected {} values {} for {}, got {}", names.size(), expected, env_name, items.size()));
  std::vector<double> state(names.size());
  for (size_t k = 0; k < names.size(); ++k) {
    char* end = nullptr;
    errno = 0;
    state[k] = std::strtod(items[k].c_str(), &end);
    if (*end != '\0' || !std::isfinite(state[k])) {
      throw io::UsageError(
          fmt::format("--init: value {} is '{}', expected a finite number", k + 1, io::printable(items[k])));
    }
  }
  return state;
}

}  // namespace exac::tools
