#pragma once
// Reading numeric columns of exac's own CSV files (metrics.csv, ...): a
// header row, comma-separated cells, no quoting. No LibTorch.
#include <string>
#include <vector>

namespace exac::io {

// The named columns as numbers, in the order asked. Throws
// std::runtime_error naming the file for a missing column or (unless
// stop_at_bad_row) a cell that is not a number; with stop_at_bad_row, rows
// from the first malformed one on are left out (a file still being written).
std::vector<std::vector<double>> read_csv_columns(const std::string& path,
                                                  const std::vector<std::string>& names,
                                                  bool stop_at_bad_row = false);

}  // namespace exac::io
