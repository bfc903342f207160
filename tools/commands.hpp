#pragma once
// One function per subcommand; each registers its options on `app` and
// returns the action to run after parsing (its exit code).
#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "tools/signals.hpp"

namespace exac::tools {

struct Command {
  CLI::App* app;
  std::function<int()> run;  // after parsing; returns the exit code
};

Command add_train(CLI::App& app);
Command add_evaluate(CLI::App& app);
Command add_rollout(CLI::App& app);
Command add_envs(CLI::App& app);
Command add_stats(CLI::App& app);
Command add_compare(CLI::App& app);
Command add_compare_task(CLI::App& app);  // hidden: one Slurm task of exac compare
Command add_export(CLI::App& app);
Command add_act(CLI::App& app);
Command add_explain(CLI::App& app);
Command add_saliency(CLI::App& app);

// Progress of long work on stderr: on a terminal a live line redrawn at most
// every 0.2 s, otherwise a plain line at most every 5 s (EXAC_PROGRESS_SECONDS
// sets it; a log of a long run may want 60) and the last one. Throws
// io::UsageError for a bad EXAC_PROGRESS_SECONDS.
double plain_progress_interval();  // EXAC_PROGRESS_SECONDS, default 5; io::UsageError when bad

class ProgressLine {
 public:
  explicit ProgressLine(std::string what);
  ~ProgressLine();
  // "WHAT: done/total (pct), elapsed, ETA". `work` in [0, 1], where given,
  // is the share of the work done, for the percentage and the estimate
  // (work whose units do not take equal time: episodes that end together).
  void update(int64_t done, int64_t total, double work = -1.0);

 private:
  std::string what_;
  bool tty_;
  double interval_;
  bool live_ = false, printed_ = false;
  double started_, last_;
};

// A ProgressLine per stage of long work, named by the stage: a new stage
// (or end()) closes the line of the one before.
class StageProgress {
 public:
  void update(const std::string& stage, int64_t done, int64_t total, double work = -1.0);
  void end() { line_.reset(); }

 private:
  std::string stage_;
  std::unique_ptr<ProgressLine> line_;
};

// Adds --seed: an integer in [0, rl::kMaxEpisodeSeed]; a negative or larger
// value is a usage error naming it (CLI11 alone would wrap -5 to 2^64 - 5).
CLI::Option* add_seed_option(CLI::App& cmd, uint64_t& seed, const std::string& help);

// "unknown option '--env.bogus' for exac train; did you mean ...?" with the
// nearest of the command's long options, or, for --env.*, the list of them.
std::string unknown_option_message(const CLI::App& cmd, const std::string& word);

// Adds --env.KEY for every environment option; given values land in `out`.
void add_env_option_flags(CLI::App& cmd, std::map<std::string, std::string>& out);

}  // namespace exac::tools
