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
  const auto byte = [&](size_t k) {
    return i + k < text.size() ? static_cast<unsigned char>(text[i + k]) : 0;
  };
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

// ascii_toml's pass over the text, one byte (or one UTF-8 character) a step.
class AsciiToml {
 public:
  AsciiToml(const std::string& text, const std::string& path) : text_(text), path_(path) {
    out_.reserve(text.size() + 16);
    if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) i_ = 3;  // a byte-order mark
  }

  std::string run() {
    while (i_ < text_.size()) {
      const char c = text_[i_];
      if (c == '\0') fail("a NUL byte (a config is text)");
      if (static_cast<unsigned char>(c) >= 0x80) {
        non_ascii();
        continue;
      }
      if (c == '\n') ++line_;
      switch (state_) {
        case State::kNormal:
          if (normal(c)) continue;
          break;
        case State::kComment:
          if (c == '\n') state_ = State::kNormal;
          out_ += c;
          break;
        case State::kBasic:
        case State::kMultiBasic:
          if (basic(c)) continue;
          break;
        case State::kLiteral:
        case State::kMultiLiteral:
          if (literal(c)) continue;
          break;
      }
      ++i_;
    }
    return out_;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw UsageError(fmt::format("config file '{}' line {}: {}", path_, line_, what));
  }
  size_t run_of(char q) const {  // how many q start at text[i]
    size_t k = 0;
    while (i_ + k < text_.size() && text_[i_ + k] == q) ++k;
    return k;
  }

  // A UTF-8 character: blanked in a comment, escaped in a string, refused elsewhere.
  void non_ascii() {
    const auto u = static_cast<unsigned char>(text_[i_]);
    const auto [cp, n] = decode_utf8(text_, i_);
    if (n == 0) fail(fmt::format("byte 0x{:02X} is not valid UTF-8", u));
    if (state_ == State::kNormal)
      fail(fmt::format("'{}' outside a comment or string (keys and table names are ASCII)",
                       text_.substr(i_, n)));
    if (state_ == State::kComment)
      out_.append(n, ' ');
    else  // inside a string: the same character as an escape
      out_ += cp <= 0xFFFF ? fmt::format("\\u{:04X}", cp) : fmt::format("\\U{:08X}", cp);
    i_ += n;
  }

  // Each returns true when it has moved past what it read itself.
  bool normal(char c) {
    if (c == '#') {
      state_ = State::kComment;
    } else if (c == '"' || c == '\'') {
      const bool multi = run_of(c) >= 3;
      state_ = c == '"' ? (multi ? State::kMultiBasic : State::kBasic)
                        : (multi ? State::kMultiLiteral : State::kLiteral);
      out_ += multi ? "\"\"\"" : "\"";
      i_ += multi ? 3 : 1;
      return true;
    }
    out_ += c;
    return false;
  }

  bool basic(char c) {
    if (c == '\\' && i_ + 1 < text_.size()) {  // an escape: its next byte is copied as it is
      if (static_cast<unsigned char>(text_[i_ + 1]) >= 0x80) fail("a backslash before a non-ASCII character");
      if (text_[i_ + 1] == '\n') ++line_;
      out_ += text_.substr(i_, 2);
      i_ += 2;
      return true;
    }
    if (c == '"' && (state_ == State::kBasic || run_of('"') >= 3)) {
      const size_t k = state_ == State::kBasic ? 1 : run_of('"');  // """"" ends with two quotes inside
      out_.append(k, '"');
      i_ += k;
      state_ = State::kNormal;
      return true;
    }
    out_ += c;
    return false;
  }

  bool literal(char c) {
    if (c == '\'' && (state_ == State::kLiteral || run_of('\'') >= 3)) {
      const size_t k = state_ == State::kLiteral ? 1 : run_of('\'');
      out_.append(k - std::min<size_t>(k, state_ == State::kLiteral ? 1 : 3), '\'');  // quotes inside
      out_ += state_ == State::kLiteral ? "\"" : "\"\"\"";
      i_ += k;
      state_ = State::kNormal;
      return true;
    }
    // The literal's characters, escaped where a basic string would read them otherwise.
    if (c == '\\' || c == '"')
      out_ += std::string("\\") + c;
    else
      out_ += c;
    return false;
  }

  const std::string& text_;
  const std::string& path_;
  std::string out_;
  size_t i_ = 0;
  int64_t line_ = 1;
  State state_ = State::kNormal;
};

}  // namespace

std::string ascii_toml(const std::string& text, const std::string& path) {
  return AsciiToml(text, path).run();
}

}  // namespace exac::io
