#include "src/io/printable.hpp"

#include <fmt/format.h>

namespace exac::io {

std::string printable(const std::string& text, size_t max_chars) {
  std::string out;
  for (size_t i = 0; i < text.size() && out.size() < max_chars; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c >= 0x7F)
      out += fmt::format("\\x{:02X}", c);
    else
      out += static_cast<char>(c);
  }
  if (out.size() >= max_chars) out += "...";
  return out;
}

}  // namespace exac::io
