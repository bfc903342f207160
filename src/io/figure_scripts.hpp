#pragma once
// gnuplot scripts as templates, one per kind of figure, filled with
// {{key}} values. Each script starts with the PNG terminal lines and is
// written next to its data, so that a user can restyle it
// (docs/user-guide.md, "Explaining an agent"). No LibTorch.
#include <map>
#include <string>

namespace exac::io {

// The template `kind` with every {{key}} replaced by values.at(key), after
// `set terminal pngcairo ... size width,height` and `set output 'name.png'`.
// Throws std::logic_error for an unknown kind or a placeholder without a value.
std::string figure_script(const std::string& kind, const std::string& name, int width, int height,
                          const std::map<std::string, std::string>& values = {});

}  // namespace exac::io
