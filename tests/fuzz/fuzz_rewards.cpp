// Fuzzes the evaluation JSON reader of exac stats and exac compare.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "tools/stats_output.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    (void)exac::tools::parse_rewards(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
  } catch (const std::runtime_error&) {
  }
  return 0;
}
