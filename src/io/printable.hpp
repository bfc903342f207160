#pragma once
// Text from a user's bytes, safe to quote in a one-line message. No LibTorch.
#include <string>

namespace exac::io {

// `text` with control and non-ASCII bytes as \xNN, cut to about max_chars
// (then "..."): one line of printable ASCII whatever the input, so that it
// is safe for a terminal and for JSON (invalid UTF-8 cannot reach dump()).
std::string printable(const std::string& text, size_t max_chars = 40);

}  // namespace exac::io
