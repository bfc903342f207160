// report.html: the page template and its style sheet, in one place.
#include <algorithm>

#include "src/explain/report_parts.hpp"
#include "src/version.hpp"

namespace exac::explain {
namespace {

constexpr const char* kStyle =
    "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
    "h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}"
    ".table{overflow-x:auto;max-width:100%}"
    "table{border-collapse:collapse;margin:1em 0;font-size:.9em}td,th{border:1px solid #ccc;padding:.25em "
    ".6em}"
    "td{text-align:right}th{background:#f4f4f4;text-align:left;vertical-align:bottom;overflow-wrap:normal;word-break:normal;hyphens:manual;min-width:4em}td:first-child{text-"
    "align:left}"
    "img{max-width:100%}"
    ".reading{background:#f0f6ff;border-left:4px solid #2c7bb6;padding:.6em 1em}figcaption{color:#555;"
    "font-size:.9em}.missing{color:#a00}code{background:#f4f4f4;padding:0 .2em}";

std::string link(const std::string& file) {
  return "<a href='" + html_attribute(file) + "'>" + html_escape(file) + "</a>";
}

std::string figure_html(const Figure& fig, bool rendered) {
  std::string s = "<figure>";
  s += rendered ? "<img src='" + html_attribute(fig.name) + ".png' alt='" + html_attribute(fig.title) + "'>"
                : "<p class='missing'>Not rendered: run <code>gnuplot " + html_escape(fig.name) +
                      ".gp</code> in this folder.</p>";
  std::string data;
  for (const auto& d : fig.data) data += (data.empty() ? "" : ", ") + link(d);
  return s + "<figcaption>" + html_escape(fig.caption) + " Data: " + (data.empty() ? "" : data + "; ") +
         "script: " + link(fig.name + ".gp") + ".</figcaption></figure>\n";
}

}  // namespace

std::string report_page(const PageInfo& info, const std::vector<Section>& sections,
                        const std::vector<std::string>& unrendered) {
  std::vector<const Figure*> figures;
  for (const auto& s : sections)
    for (const auto& f : s.figures) figures.push_back(&f);
  auto figure = [&](const std::string& name) {
    for (const auto* f : figures)
      if (f->name == name)
        return figure_html(*f,
                           std::find(unrendered.begin(), unrendered.end(), name + ".gp") == unrendered.end());
    return std::string();
  };
  std::string html =
      "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'><title>exac explanation: " +
      html_escape(info.model_kind) + "</title>\n<style>" + kStyle + "</style></head><body>\n";
  html += "<h1>Why does this agent act as it does?</h1>\n<p>" + html_escape(info.checkpoint) + " — " +
          html_escape(info.model_kind) + (info.mode.empty() ? "" : " (mode " + html_escape(info.mode) + ")") +
          " on " + html_escape(info.env_name) + ". Made by exac " + kVersion +
          ". Every number below comes from the files in this folder (<a href='steps.csv'>steps.csv</a> holds "
          "every "
          "recorded step).</p>\n";
  for (const auto& s : sections) {
    if (s.key.empty()) continue;
    if (!s.heading.empty()) html += "<h2>" + html_escape(s.heading) + "</h2>\n";
    if (!s.reading.empty()) html += "<p class='reading'>" + html_escape(s.reading) + "</p>\n";
    for (const auto& item : s.body) html += item == "#table" ? s.table_html : figure(item);
  }
  html +=
      "<h2>Files</h2>\n<p>Tables as JSON, CSV and Markdown: saliency, pca, hidden_pca, probes, clusters, "
      "checks_randomisation, checks_deletion, checks_agreement. Each "
      "figure's "
      "data (.dat) and gnuplot script (.gp) are beside its PNG.</p>\n</body></html>\n";
  return html;
}

}  // namespace exac::explain
