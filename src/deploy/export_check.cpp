#include "src/deploy/export_check.hpp"

#include <cstdint>
#include <stdexcept>

#include "src/io/files.hpp"

namespace exac::deploy {
namespace {

struct Reader {
  const std::string& b;
  uint64_t u(uint64_t at, int bytes) const {  // little-endian; the caller checked the range
    uint64_t v = 0;
    for (int k = bytes - 1; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(b[at + static_cast<uint64_t>(k)]);
    return v;
  }
  bool has(uint64_t at, uint64_t len) const { return at <= b.size() && len <= b.size() - at; }
};

[[noreturn]] void bad(const std::string& path, const std::string& what) {
  throw std::runtime_error("'" + path + "' is not a valid TorchScript export: " + what);
}

// Walks the pickle opcodes (protocols 0-5) of [begin, end): every argument
// and every declared length inside the range, memo indices no larger than
// the memo, and a STOP at the end.
void check_pickle(const Reader& r, uint64_t begin, uint64_t end, const std::string& name, const std::string& path) {
  uint64_t pos = begin, memo = 0;
  auto need = [&](uint64_t len) {
    if (len > end - pos) bad(path, name + ": a pickle argument runs past the end of its entry");
  };
  auto line = [&]() {  // a newline-terminated text argument
    while (pos < end && r.b[pos] != '\n') ++pos;
    if (pos == end) bad(path, name + ": unterminated pickle text argument");
    ++pos;
  };
  auto get = [&](uint64_t id) {
    if (id >= memo) bad(path, name + ": pickle memo index " + std::to_string(id) + " was never stored");
  };
  auto put = [&](uint64_t id) {
    if (id > memo) bad(path, name + ": pickle memo index " + std::to_string(id) + " skips ahead of the memo");
    if (id == memo) ++memo;
  };
  while (pos < end) {
    const auto op = static_cast<unsigned char>(r.b[pos++]);
    uint64_t len = 0;
    switch (op) {
      case '.':  // STOP
        return;
      case '(': case '0': case '1': case '2': case 'N': case 'Q': case 'R': case 'a': case 'b': case 'd':
      case '}': case 'e': case 'l': case ']': case 'o': case 's': case 't': case ')': case 'u': case 0x81:
      case 0x85: case 0x86: case 0x87: case 0x88: case 0x89: case 0x8f: case 0x90: case 0x91: case 0x92:
      case 0x93: case 0x97: case 0x98:
        break;
      case 0x94:  // MEMOIZE
        ++memo;
        break;
      case 'K': case 0x80: case 0x82: need(1); pos += 1; break;  // BININT1, PROTO, EXT1
      case 'M': case 0x83: need(2); pos += 2; break;              // BININT2, EXT2
      case 'J': case 0x84: need(4); pos += 4; break;              // BININT, EXT4
      case 'G': need(8); pos += 8; break;                         // BINFLOAT
      case 0x95: need(8); pos += 8; break;                        // FRAME (its length is checked by what follows)
      case 'h': need(1); get(r.u(pos, 1)); pos += 1; break;       // BINGET
      case 'j': need(4); get(r.u(pos, 4)); pos += 4; break;       // LONG_BINGET
      case 'q': need(1); put(r.u(pos, 1)); pos += 1; break;       // BINPUT
      case 'r': need(4); put(r.u(pos, 4)); pos += 4; break;       // LONG_BINPUT
      case 'U': case 0x8c: case 'C': case 0x8a:  // SHORT_BINSTRING, SHORT_BINUNICODE, SHORT_BINBYTES, LONG1
        need(1);
        len = r.u(pos, 1);
        pos += 1;
        need(len);
        pos += len;
        break;
      case 'T': case 'X': case 'B': case 0x8b:  // BINSTRING, BINUNICODE, BINBYTES, LONG4
        need(4);
        len = r.u(pos, 4);
        pos += 4;
        need(len);
        pos += len;
        break;
      case 0x8d: case 0x8e: case 0x96:  // BINUNICODE8, BINBYTES8, BYTEARRAY8
        need(8);
        len = r.u(pos, 8);
        pos += 8;
        need(len);
        pos += len;
        break;
      case 'I': case 'L': case 'F': case 'S': case 'V': case 'P': line(); break;
      case 'g': line(); break;        // GET (text): not used by LibTorch's writer
      case 'p': line(); ++memo; break;  // PUT (text)
      case 'c': case 'i': line(); line(); break;  // GLOBAL, INST
      default:
        bad(path, name + ": unknown pickle opcode " + std::to_string(op));
    }
  }
  bad(path, name + ": the pickle has no STOP");
}

}  // namespace

void check_export_bytes(const std::string& bytes, const std::string& path) {
  const Reader r{bytes};
  const uint64_t size = bytes.size();
  // End of central directory: 22 bytes plus a comment of up to 65535.
  if (size < 22) bad(path, "too short for a zip archive");
  uint64_t eocd = size - 22;
  const uint64_t lowest = size > 22 + 65535 ? size - 22 - 65535 : 0;
  while (r.u(eocd, 4) != 0x06054b50) {
    if (eocd == lowest) bad(path, "no zip directory (not a TorchScript file, or truncated)");
    --eocd;
  }
  uint64_t entries = r.u(eocd + 10, 2), cd_size = r.u(eocd + 12, 4), cd_offset = r.u(eocd + 16, 4);
  if (entries == 0xffff || cd_size == 0xffffffff || cd_offset == 0xffffffff) {  // zip64
    if (eocd < 20 || r.u(eocd - 20, 4) != 0x07064b50) bad(path, "a zip64 directory without its locator");
    const uint64_t z64 = r.u(eocd - 20 + 8, 8);
    if (!r.has(z64, 56) || r.u(z64, 4) != 0x06064b50) bad(path, "the zip64 directory lies outside the file");
    entries = r.u(z64 + 32, 8);
    cd_size = r.u(z64 + 40, 8);
    cd_offset = r.u(z64 + 48, 8);
  }
  if (!r.has(cd_offset, cd_size)) bad(path, "the zip directory lies outside the file");
  uint64_t at = cd_offset;
  for (uint64_t k = 0; k < entries; ++k) {
    if (!r.has(at, 46) || r.u(at, 4) != 0x02014b50) bad(path, "a damaged zip directory entry");
    const uint64_t method = r.u(at + 10, 2), name_len = r.u(at + 28, 2), extra_len = r.u(at + 30, 2),
                   comment_len = r.u(at + 32, 2);
    uint64_t packed = r.u(at + 20, 4), unpacked = r.u(at + 24, 4), local = r.u(at + 42, 4);
    if (!r.has(at + 46, name_len + extra_len + comment_len)) bad(path, "a zip directory entry runs past the file");
    const std::string name = bytes.substr(at + 46, name_len);
    // zip64 sizes and offset, in that order, for the fields that overflowed.
    uint64_t e = at + 46 + name_len;
    const uint64_t extra_end = e + extra_len;
    while (e + 4 <= extra_end) {
      const uint64_t id = r.u(e, 2), len = r.u(e + 2, 2);
      if (e + 4 + len > extra_end) bad(path, name + ": a damaged zip extra field");
      if (id == 0x0001) {
        uint64_t f = e + 4;
        auto take = [&](uint64_t& v) {
          if (v != 0xffffffff) return;
          if (f + 8 > e + 4 + len) bad(path, name + ": a short zip64 extra field");
          v = r.u(f, 8);
          f += 8;
        };
        take(unpacked);
        take(packed);
        take(local);
      }
      e += 4 + len;
    }
    const bool pickle = name.size() >= 4 && name.compare(name.size() - 4, 4, ".pkl") == 0;
    // LibTorch stores tensors and pickles and deflates source code: nothing else.
    if (method != 0 && (method != 8 || pickle)) bad(path, name + ": compression method " + std::to_string(method));
    if (method == 0 && packed != unpacked) bad(path, name + ": stored sizes disagree");
    if (method == 8 && unpacked / 1032 > packed) bad(path, name + ": claims more than deflate can expand to");
    if (!r.has(local, 30) || r.u(local, 4) != 0x04034b50) bad(path, name + ": its zip header lies outside the file");
    const uint64_t data = local + 30 + r.u(local + 26, 2) + r.u(local + 28, 2);
    if (!r.has(data, packed)) bad(path, name + ": its data runs past the end of the file");
    // A stored entry must match its CRC-32 (LibTorch's reader does not check it):
    // damaged tensors or pickles stop here, before anything reads them.
    if (method == 0 && io::crc32(bytes.data() + data, packed) != r.u(at + 16, 4))
      bad(path, name + ": its bytes do not match their CRC-32 (the file is damaged)");
    if (pickle) check_pickle(r, data, data + packed, name, path);
    at += 46 + name_len + extra_len + comment_len;
  }
}

}  // namespace exac::deploy
