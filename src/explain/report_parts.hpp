#pragma once
// Internal to exac explain: the pieces every report section is built from
// (tables, the output folder, figures, plain-language readings) and the
// section functions. No LibTorch.
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "src/explain/analysis.hpp"
#include "src/explain/recorder.hpp"
#include "src/explain/report.hpp"
#include "src/io/table.hpp"

namespace exac::explain {

using io::html_escape;                          // text: < > & "
using io::num;                                  // %g with `digits` significant digits; "n/a" when not finite
using io::Table;                                // a table written as CSV, Markdown and HTML
std::string pct(double share);                  // 0.25 -> "25%"
std::string html_attribute(const std::string& s);  // a value inside single quotes: also '
std::string argmax_name(const std::vector<std::string>& names, const std::vector<double>& v);
double correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b);  // Pearson's r (0 for a constant)
Matrix matrix(const std::vector<float>& v, int64_t rows, int64_t cols);  // row-major floats -> Matrix
std::pair<int64_t, int64_t> first_episode(const Recording& r);           // rows [begin, end) of episode 0
// |map| of variable j summed over the window at recorded step i (map: [N, T, F]).
double window_sum(const std::vector<float>& map, const Recording& r, int64_t i, int64_t j);

// The output folder: every file written goes through here and is listed.
class Output {
 public:
  explicit Output(std::string dir) : dir_(std::move(dir)) {}
  void write(const std::string& name, const std::string& text);
  void tables(const std::string& stem, const Table& t, const nlohmann::json& j);  // stem.json, .csv, .md
  const std::string& dir() const { return dir_; }
  std::vector<std::string> written;

 private:
  std::string dir_;
};

// One figure: name.gp (and its data) written by a section, name.png rendered at the end.
struct Figure {
  std::string name, title, caption;
  std::vector<std::string> data;  // the data files the script reads
};

// A section of the report: its heading, plain-language reading, and body in
// page order (figure names, or "#table" for its table).
struct Section {
  std::string key, heading;  // heading empty: shown above the first section
  std::string reading;
  std::vector<Figure> figures;
  std::string table_html;
  std::vector<std::string> body;
};

// Every step of the recording, one row each (steps.csv).
std::string steps_csv(const Recording& r);

// The states' PCA, shared by the PCA, hidden-state and cluster sections.
struct StatesPca {
  Matrix states;  // [steps, F] raw observations
  Pca pca;        // standardised
};

Section saliency_section(const Recording& r, const ExplainOptions& o, Output& out);
Section attention_section(const Recording& r, Output& out);  // empty key: the model has no attention
Section pca_section(const Recording& r, const StatesPca& s, Output& out);
Section hidden_section(const Recording& r, const StatesPca& s, Output& out);  // empty key: no hidden states
// t-SNE of the standardised states [steps, F] (raw observations), with the
// options' perplexity (at most (steps - 1) / 3), method, iterations and seed.
Tsne states_tsne(const Matrix& states, const ExplainOptions& o);
// tsne: states_tsne(s.states, o), which the caller may have computed beside other work.
Section clusters_section(const Recording& r, const StatesPca& s, const ExplainOptions& o, const Tsne& tsne,
                         Output& out);
// Empty key when the recording has no checks.
Section checks_section(const Recording& r, Output& out);
// From the run's metrics.csv beside the checkpoint; empty key when there is none.
Section learning_section(const std::string& checkpoint, Output& out);

// Readings whose words follow from the numbers they cite (tested against
// them in tests/explain_test.cpp), so that a sentence never contradicts its
// own table:
// the agreement of gradients with integrated gradients, per variable
// (NaN: not available), with the range, the variables at its ends, and the
// mean; "alike" only when every variable agrees at rho >= 0.7, "differently"
// only when none reaches 0.3. Empty when no value is finite.
std::string agreement_phrase(const std::vector<std::string>& variables, const std::vector<double>& rho);
// Mean feature attention per variable: which variable it favours, or that
// it is flat (highest and lowest mean weights within 0.05 of each other).
std::string feature_attention_phrase(const std::vector<std::string>& variables, const std::vector<double>& mean);

struct PageInfo {
  std::string checkpoint, model_kind, mode, env_name;
};
// report.html: the page and its style sheet, from the sections in order.
std::string report_page(const PageInfo& info, const std::vector<Section>& sections,
                        const std::vector<std::string>& unrendered);

}  // namespace exac::explain
