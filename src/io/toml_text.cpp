#include "src/io/toml_text.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdint>

#include "src/io/config.hpp"

namespace exac::io {
namespace {

// The code point of the UTF-8 sequence at text[i] and its length in bytes;
// length 0 where the bytes are not valid UTF-8 (overlong forms, surrogates
// and code points past U+10FFFF included: RFC 3629's table).
std::pair<uint32_t, size_t> decode_utf8(const std::string& text, size_t i) {
  const auto byte = [&](size_t k) { return i + k < text.size() ? static_cast<unsigned char>(text[i + k]) : 0; };
  const unsigned char b0 = byte(0);
  size_t n = 0;
  uint32_t cp = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // the second byte's range
  if (b0 >= 0xC2 && b0 <= 0xDF) {
    n = 2, cp = b0 & 0x1Fu;
  } else if (b0 >= 0xE0 && b0 <= 0xEF) {
    n = 3, cp = b0 & 0x0Fu;
    if (b0 == 0xE0) lo = 0xA0;
    if (b0 == 0xED) hi = 0x9F;
  } else if (b0 >= 0xF0 && b0 <= 0xF4) {
    n = 4, cp = b0 & 0x07u;
    if (b0 == 0xF0) lo = 0x90;
    if (b0 == 0xF4) hi = 0x8F;
  } else {
    return {0, 0};
  }
  for (size_t k = 1; k < n; ++k) {
    const unsigned char b = byte(k);
    if (b < (k == 1 ? lo : 0x80) || b > (k == 1 ? hi : 0xBF)) return {0, 0};
    cp = (cp << 6) | (b & 0x3Fu);
  }
  return {cp, n};
}

enum class State { kNormal, kComment, kBasic, kMultiBasic, kLiteral, kMultiLiteral };

}  // namespace

std::string ascii_toml(const std::string& text, const std::string& path) {
  std::string out;
  out.reserve(text.size() + 16);
  size_t i = 0;
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) i = 3;  // a byte-order mark
  int64_t line = 1;
  const auto fail = [&](const std::string& what) {
    throw UsageError(fmt::format("config file '{}' line {}: {}", path, line, what));
  };
  const auto run_of = [&](char q) {  // how many q start at text[i]
    size_t k = 0;
    while (i + k < text.size() && text[i + k] == q) ++k;
    return k;
  };
  State state = State::kNormal;
  while (i < text.size()) {
    const char c = text[i];
    const auto u = static_cast<unsigned char>(c);
    if (c == '\0') fail("a NUL byte (a config is text)");
    if (u >= 0x80) {
      const auto [cp, n] = decode_utf8(text, i);
      if (n == 0) fail(fmt::format("byte 0x{:02X} is not valid UTF-8", u));
      if (state == State::kNormal)
        fail(fmt::format("'{}' outside a comment or string (keys and table names are ASCII)", text.substr(i, n)));
      if (state == State::kComment)
        out.append(n, ' ');
      else  // inside a string: the same character as an escape
        out += cp <= 0xFFFF ? fmt::format("\\u{:04X}", cp) : fmt::format("\\U{:08X}", cp);
      i += n;
      continue;
    }
    if (c == '\n') ++line;
    switch (state) {
      case State::kNormal:
        if (c == '#') {
          state = State::kComment;
        } else if (c == '"' || c == '\'') {
          const bool multi = run_of(c) >= 3;
          state = c == '"' ? (multi ? State::kMultiBasic : State::kBasic)
                           : (multi ? State::kMultiLiteral : State::kLiteral);
          out += multi ? "\"\"\"" : "\"";
          i += multi ? 3 : 1;
          continue;
        }
        out += c;
        break;
      case State::kComment:
        if (c == '\n') state = State::kNormal;
        out += c;
        break;
      case State::kBasic:
      case State::kMultiBasic:
        if (c == '\\' && i + 1 < text.size()) {  // an escape: its next byte is copied as it is
          if (static_cast<unsigned char>(text[i + 1]) >= 0x80) fail("a backslash before a non-ASCII character");
          if (text[i + 1] == '\n') ++line;
          out += text.substr(i, 2);
          i += 2;
          continue;
        }
        if (c == '"' && (state == State::kBasic || run_of('"') >= 3)) {
          const size_t k = state == State::kBasic ? 1 : run_of('"');  // """"" ends with two quotes inside
          out.append(k, '"');
          i += k;
          state = State::kNormal;
          continue;
        }
        out += c;
        break;
      case State::kLiteral:
      case State::kMultiLiteral:
        if (c == '\'' && (state == State::kLiteral || run_of('\'') >= 3)) {
          const size_t k = state == State::kLiteral ? 1 : run_of('\'');
          out.append(k - std::min<size_t>(k, state == State::kLiteral ? 1 : 3), '\'');  // quotes inside
          out += state == State::kLiteral ? "\"" : "\"\"\"";
          i += k;
          state = State::kNormal;
          continue;
        }
        // The literal's characters, escaped where a basic string would read them otherwise.
        if (c == '\\' || c == '"')
          out += std::string("\\") + c;
        else
          out += c;
        break;
    }
    ++i;
  }
  return out;
}

}  // namespace exac::io
