// Fuzzes the checkpoint container (magic, sizes, CRC, version) and, when it
// decodes, the header's JSON and config as load_checkpoint reads them. The
// LibTorch payload itself is not fuzzed here (LibTorch's own parser).
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "src/io/config.hpp"
#include "src/io/files.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  // Half the inputs get a correct checksum, so that the fuzzer reaches the header.
  if (size > 24 && (data[0] & 1)) {
    const uint32_t crc = exac::io::crc32(bytes.data(), bytes.size() - 4);
    for (int i = 0; i < 4; ++i) bytes[bytes.size() - 4 + i] = static_cast<char>((crc >> (8 * i)) & 0xff);
  }
  exac::io::CheckpointBlob blob;
  try {
    blob = exac::io::decode_checkpoint(bytes, "fuzz.pt");
  } catch (const std::runtime_error&) {
    return 0;
  }
  try {
    const auto header = nlohmann::json::parse(blob.header);
    exac::io::Config c = exac::io::from_json(header.at("config").dump());
    c.validate();
  } catch (const nlohmann::json::exception&) {
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
