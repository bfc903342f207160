#pragma once
// What a config's text becomes before toml++ reads it. No LibTorch.
#include <string>

namespace exac::io {

// `text` as ASCII TOML with the same meaning: a leading byte-order mark
// dropped; UTF-8 in comments blanked (one space per byte); UTF-8 in strings
// written as \uXXXX / \UXXXXXXXX escapes, literal strings ('...', '''...''')
// rewritten as basic strings so that they can hold the escapes. Debian's
// toml++ 3.3 reaches undefined behaviour on some raw non-ASCII input (valid
// UTF-8 included; crashers in tests/fuzz/crashes/config), so it never sees
// any. Throws UsageError naming `path`, the line and the byte for invalid
// UTF-8, a NUL byte, or non-ASCII outside a comment or string (bare keys and
// table names are ASCII in every exac config).
std::string ascii_toml(const std::string& text, const std::string& path);

}  // namespace exac::io
