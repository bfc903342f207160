// Fuzzes the regime schedule parser (--env.regimes 'EPISODE:PARAM=VALUE;...')
// and checks that what it accepts formats and parses back to the same.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "envs/cartpole.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto regimes = exac::envs::parse_regimes(text);
    const std::string again = exac::envs::format_regimes(regimes);
    if (exac::envs::format_regimes(exac::envs::parse_regimes(again)) != again) __builtin_trap();
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
