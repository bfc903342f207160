#pragma once
#include <cstdlib>
#include <filesystem>
#include <string>

namespace exac::testing {
// A fresh directory for one test, under EXAC_TEST_TMP (set by ctest) or /tmp.
inline std::string temp_dir(const std::string& name) {
  const char* base = std::getenv("EXAC_TEST_TMP");
  const std::filesystem::path dir = std::filesystem::path(base ? base : "/tmp/exac_test") / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}
}  // namespace exac::testing
