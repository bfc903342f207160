#pragma once
// `exac rollout`'s --actions and --init parsers: plain C++ (no CLI11, no
// LibTorch), so that they can be fuzzed alone (tests/fuzz/fuzz_rollout_input.cpp).
#include <string>
#include <vector>

namespace exac::tools {

// Items separated by commas, blanks or newlines.
std::vector<std::string> split_list(const std::string& text);

// Actions, each a single digit in [0, num_actions). `origin` names where the
// text came from for the message ("" or " (in file F)"). Throws
// io::UsageError naming the first bad item, or an empty list.
std::vector<int> parse_action_list(const std::string& text, int num_actions, const std::string& origin);

// Continuous actions: finite numbers, `size` per step (values outside the
// action's bounds are the environment's to clip). Throws io::UsageError
// naming the first bad item, a count that is not a multiple of size, or an
// empty list.
std::vector<double> parse_action_values(const std::string& text, int size, const std::string& origin);

// The physical state: exactly names.size() finite numbers. Throws
// io::UsageError naming the count or the first bad value.
std::vector<double> parse_initial_state(const std::string& text, const std::vector<std::string>& names,
                                        const std::string& env_name);

}  // namespace exac::tools
