// Fuzzes the loading of a TorchScript export, as `exac act --model FILE`
// and `exac evaluate --model FILE` do it: exac's own checks (not a
// checkpoint, the attributes, the weights' CRC-32, the environment in the
// metadata) around LibTorch's zip and pickle readers. Any input must end in
// a std::exception, never in a crash. The harness has no LibTorch headers;
// libFuzzer's coverage covers it and exac's byte checks before LibTorch
// (src/deploy/export_check.cpp, compiled in by tools/fuzz.sh); LibTorch and
// the rest of exac are not instrumented. Seeds: the shipped exports.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <sstream>
#include <string>

#include "src/deploy/deploy.hpp"

namespace {
char scratch[64];  // a plain array: the exit handler runs after static strings are destroyed

const char* scratch_path() {  // one file per process, removed at exit
  if (scratch[0] == '\0') {
    std::snprintf(scratch, sizeof scratch, "/tmp/exac-fuzz-export-%d.pt", static_cast<int>(::getpid()));
    std::atexit([] { std::remove(scratch); });
  }
  return scratch;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = scratch_path();
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  std::istringstream in("0.01,0.02,0.03,0.04\n");
  std::ostringstream out, err;
  try {
    (void)exac::deploy::act_stream(path, in, out, err, exac::deploy::ActOptions{});
  } catch (const std::exception&) {
  }
  return 0;
}
