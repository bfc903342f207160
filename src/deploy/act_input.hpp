#pragma once
// The `exac act` line parser: no LibTorch, so that it can be fuzzed alone
// (tests/fuzz/fuzz_act_line.cpp).
#include <cstdint>
#include <string>
#include <vector>

namespace exac::deploy {

// The line without leading and trailing blanks (spaces, tabs, CR).
std::string trim(const std::string& s);

// One observation of `size` finite numbers, comma/blank separated or a JSON
// array, into `out`; false with a one-line reason in `error` otherwise. An
// empty line is not an observation (act treats it as an episode boundary).
bool parse_observation(const std::string& line, int64_t size, std::vector<float>& out, std::string& error);

}  // namespace exac::deploy
