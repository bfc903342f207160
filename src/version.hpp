#pragma once
namespace exac {
inline constexpr const char* kVersion = "0.1.0";
}
