#pragma once
// exac's one table writer and one number format, for every table it prints
// or writes (explain's report, compare's Table 5, exac stats). No LibTorch.
#include <string>
#include <vector>

namespace exac::io {

// %g with `digits` significant digits; "n/a" where v is not finite.
std::string num(double v, int digits = 4);

// Text for HTML: < > & " escaped.
std::string html_escape(const std::string& s);

// A table of text cells written as CSV, Markdown or HTML.
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string csv() const;
  std::string md() const;    // | a | b |, then | --- | --- |, then one line per row
  std::string html() const;  // <div class='table'><table>...</table></div>
};

}  // namespace exac::io
