#pragma once
// exac's checks of a TorchScript export's bytes before LibTorch reads them:
// the zip directory must lie inside the file, every stored entry must match
// its CRC-32, and every pickle must be well formed with every length it
// declares inside its entry. LibTorch's
// unpickler allocates what a length field claims before it reads, so a
// damaged length (found by tests/fuzz/fuzz_export.cpp) cost 4.3 GB of memory
// on the way to its error. No LibTorch here, so that the checks are fuzzed
// with full coverage.
#include <string>

namespace exac::deploy {

// Throws std::runtime_error naming `path` and the first problem.
void check_export_bytes(const std::string& bytes, const std::string& path);

}  // namespace exac::deploy
