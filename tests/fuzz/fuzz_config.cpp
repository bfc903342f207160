// Fuzzes the config parsers: TOML text (parse_config_text), the `--key value`
// overrides (set_field) and validate(). Input: TOML, then optionally a line
// "#--KEY=VALUE" per override. Any exception but io::UsageError is a bug.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "src/io/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  exac::io::Config c;
  try {
    c = exac::io::parse_config_text(text, "fuzz.toml");
  } catch (const exac::io::UsageError&) {
  }
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("#--", 0) != 0) continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    try {
      exac::io::set_field(c, line.substr(3, eq - 3), line.substr(eq + 1));
    } catch (const exac::io::UsageError&) {
    }
  }
  try {
    c.validate();
    (void)exac::io::from_json(exac::io::to_json(c));  // the checkpoint's copy reads back
    (void)exac::io::parse_config_text(exac::io::to_toml(c), "resolved.toml");
  } catch (const exac::io::UsageError&) {
  }
  return 0;
}
