#pragma once
// gnuplot scripts from templates filled with {{key}} values; each template
// lives beside the report section that draws its figure. Each script starts
// with the PNG terminal lines and is written next to its data, so that a user
// can restyle it (docs/user-guide.md, "Explaining an agent"). No LibTorch.
#include <map>
#include <string>

namespace exac::io {

// body_template with every {{key}} replaced by values.at(key), after
// `set terminal pngcairo ... size width,height` and `set output 'name.png'`.
// Throws std::logic_error for a placeholder without a value.
std::string figure_script(const char* body_template, const std::string& name, int width, int height,
                          const std::map<std::string, std::string>& values = {});

}  // namespace exac::io
