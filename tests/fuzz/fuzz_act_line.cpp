// Fuzzes the `exac act` line parser: the first byte picks the expected
// observation size (1-8), the rest is the line. Whatever it accepts must be
// exactly that many finite floats; whatever it refuses must say why in one line.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "src/deploy/act_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const int64_t want = 1 + data[0] % 8;
  const std::string line = exac::deploy::trim(std::string(reinterpret_cast<const char*>(data + 1), size - 1));
  std::vector<float> out;
  std::string error;
  if (exac::deploy::parse_observation(line, want, out, error)) {
    if (static_cast<int64_t>(out.size()) != want) __builtin_trap();
    for (float v : out)
      if (!std::isfinite(v)) __builtin_trap();  // the model gets float32: 1e300 must be refused, not inf
  } else if (error.empty() || error.find('\n') != std::string::npos) {
    __builtin_trap();
  }
  return 0;
}
