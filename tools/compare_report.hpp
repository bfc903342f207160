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
  int64_t train_steps = 0;    // > 0: the budget is env steps (curves over env steps)
  int64_t shift_window = 20;  // W: episodes before and after a regime shift
  std::vector<int64_t> training_seeds;  // train.seed of each study seed, in order
  int64_t seed_spacing = 1;             // between consecutive training seeds
};

// Adaptation to one regime shift of one run (metrics.csv's regime column):
// regime k begins at the first training episode that plays it.
struct ShiftResult {
  int64_t regime = 0;   // k >= 1
  int64_t episode = 0;  // training episode (1-based) of regime k's first episode
  double before = 0;    // mean reward of the last W episodes of regime k - 1
  double after = 0;     // mean reward of the first W episodes of regime k
  double recovery = 0;  // episodes of regime k until the mean of the last W is within 5% of `before`; NaN: never
};
// W episodes on each side; regimes[i] of episode i. Shifts to regimes with
// fewer than W episodes, or after fewer than W, are left out.
std::vector<ShiftResult> regime_shifts(const std::vector<double>& rewards, const std::vector<double>& regimes,
                                       int64_t window);

// One config's runs, per seed in seed order.
struct ConfigResults {
  std::vector<int64_t> seeds;      // each run's train.seed
  std::vector<double> seed_means;  // each run's mean evaluation reward (its score across seeds)
  std::vector<std::vector<double>> rewards,
      curves;  // evaluation rewards; training rewards (within the budget)
  std::vector<std::vector<double>> curve_steps;  // env steps when each training episode ended
  std::vector<double> pooled, train_time, convergence, switch_freq, env_steps;
  std::vector<std::vector<ShiftResult>> shifts;  // per seed (empty without a regime schedule)
};

// Reads eval.json, summary.json and metrics.csv of every run.
std::map<std::string, ConfigResults> read_compare_results(const std::vector<CompareRun>& runs,
                                                          const CompareSettings& s);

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
