#pragma once
// exac compare's results: every run's evaluation and training curve read
// back, the paper's Table 5 as Markdown, CSV and JSON (written in one
// place), and the two figures.
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tools/compare_jobs.hpp"

namespace exac::tools {

struct CompareSettings {
  std::string env;
  std::vector<std::string> labels;  // the first is compared against each other
  int64_t seeds = 0, train_episodes = 0, eval_episodes = 0, bootstrap = 0;
  uint64_t eval_seed = 0;
};

// One config's runs, per seed in seed order.
struct ConfigResults {
  std::vector<std::vector<double>> rewards,
      curves;  // evaluation rewards; training rewards (first train_episodes)
  std::vector<double> pooled, train_time, convergence, switch_freq;
};

// Reads eval.json, summary.json and metrics.csv of every run.
std::map<std::string, ConfigResults> read_compare_results(const std::vector<CompareRun>& runs,
                                                          int64_t train_episodes);

struct Table5 {
  std::string md, csv;
  nlohmann::json results;
};
Table5 table5(const CompareSettings& s, const std::map<std::string, ConfigResults>& data);

// table.md, table.csv, results.json, and the figures with their data and
// scripts (rendered when gnuplot is there). Returns the render hint, or "".
std::string write_compare_outputs(const std::string& dir, const CompareSettings& s, const Table5& t,
                                  const std::map<std::string, ConfigResults>& data);

}  // namespace exac::tools
