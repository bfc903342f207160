#include "src/io/csv.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

#include "src/io/files.hpp"

namespace exac::io {
namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

bool parse_number(const std::string& text, double& out) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return *end == '\0' && errno != ERANGE;
}

}  // namespace

std::vector<std::vector<double>> read_csv_columns(const std::string& path,
                                                  const std::vector<std::string>& names,
                                                  bool stop_at_bad_row) {
  std::istringstream in(read_file(path));
  std::string line;
  std::getline(in, line);
  const auto header = split(line);
  std::vector<size_t> at;
  for (const auto& name : names) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) throw std::runtime_error("'" + path + "' has no column " + name);
    at.push_back(static_cast<size_t>(it - header.begin()));
  }
  std::vector<std::vector<double>> out(names.size());
  for (int64_t row = 2; std::getline(in, line); ++row) {
    const auto cells = split(line);
    std::vector<double> values(at.size());
    bool ok = true;
    for (size_t k = 0; k < at.size() && ok; ++k)
      ok = at[k] < cells.size() && parse_number(cells[at[k]], values[k]);
    if (!ok) {
      if (stop_at_bad_row) break;
      throw std::runtime_error("'" + path + "' line " + std::to_string(row) +
                               ": expected numbers in columns " + names.front() +
                               (names.size() > 1 ? ", ..." : ""));
    }
    for (size_t k = 0; k < at.size(); ++k) out[k].push_back(values[k]);
  }
  return out;
}

}  // namespace exac::io
