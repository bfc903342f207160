#pragma once
// Files that are never half-written, and the checkpoint container.
#include <cstdint>
#include <string>

namespace exac::io {

// Writes data to path.tmp.PID, flushes and fsyncs it, then renames it over
// path (atomic on POSIX). Throws std::runtime_error naming the path.
void write_file_atomic(const std::string& path, const std::string& data);
// Throws std::runtime_error naming the path.
std::string read_file(const std::string& path);

uint32_t crc32(const void* data, size_t size, uint32_t crc = 0);

inline constexpr uint32_t kCheckpointFormatVersion = 1;

// Checkpoint container, all integers little-endian:
//   "EXACCKPT" | u32 format version | u64 header size | header (JSON) |
//   u64 payload size | payload (LibTorch archive) | u32 CRC-32 of all before.
struct CheckpointBlob {
  std::string header;   // JSON text
  std::string payload;  // LibTorch serialized archive
};
std::string encode_checkpoint(const CheckpointBlob& blob);
// Throws std::runtime_error with one line that names path and the problem
// (not a checkpoint, truncated, corrupted, unsupported version).
CheckpointBlob decode_checkpoint(const std::string& bytes, const std::string& path);

}  // namespace exac::io
