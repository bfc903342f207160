// Fuzzes `exac rollout`'s --actions and --init parsers. The first byte picks
// the action count (2 or 3; as a continuous action's size, 2 or 3 values per
// step) and the state size (1-4); the rest is the text. Accepted actions are
// in range, accepted values finite and whole steps, accepted states finite;
// a refusal is an io::UsageError of one printable line.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "src/io/config.hpp"
#include "tools/rollout_input.hpp"

namespace {
void check_message(const std::string& m) {
  for (char c : m)
    if (c == '\n' || c == '\0') __builtin_trap();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const int actions = 2 + data[0] % 2;
  const std::vector<std::string> names(1 + (data[0] >> 1) % 4, "v");
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    for (int a : exac::tools::parse_action_list(text, actions, ""))
      if (a < 0 || a >= actions) __builtin_trap();
  } catch (const exac::io::UsageError& e) {
    check_message(e.what());
  }
  try {
    const auto values = exac::tools::parse_action_values(text, actions, "");
    if (values.empty() || values.size() % static_cast<size_t>(actions) != 0) __builtin_trap();
    for (double v : values)
      if (!std::isfinite(v)) __builtin_trap();
  } catch (const exac::io::UsageError& e) {
    check_message(e.what());
  }
  try {
    const auto state = exac::tools::parse_initial_state(text, names, "Env-v0");
    if (state.size() != names.size()) __builtin_trap();
    for (double v : state)
      if (!std::isfinite(v)) __builtin_trap();
  } catch (const exac::io::UsageError& e) {
    check_message(e.what());
  }
  return 0;
}
