#pragma once
// One function per subcommand; each registers its options on `app` and
// returns the action to run after parsing (its exit code).
#include <CLI/CLI.hpp>
#include <atomic>
#include <functional>
#include <map>
#include <string>
#include <cstdint>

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
Command add_export(CLI::App& app);
Command add_act(CLI::App& app);
Command add_explain(CLI::App& app);
Command add_saliency(CLI::App& app);

// Installs SIGINT/SIGTERM handlers that set the returned flag.
const std::atomic<bool>& install_stop_handlers();
int stop_signal();  // the signal that set the flag (0: none)

// Progress of long work on stderr: on a terminal a live line redrawn at most
// every 0.2 s, otherwise a plain line at most every 5 s (and the last one).
class ProgressLine {
 public:
  explicit ProgressLine(std::string what);
  ~ProgressLine();
  void update(int64_t done, int64_t total);  // "WHAT: done/total (pct) elapsed, ETA"

 private:
  std::string what_;
  bool tty_;
  bool live_ = false, printed_ = false;
  double started_, last_;
};

// Adds --seed: an integer in [0, rl::kMaxEpisodeSeed]; a negative or larger
// value is a usage error naming it (CLI11 alone would wrap -5 to 2^64 - 5).
CLI::Option* add_seed_option(CLI::App& cmd, uint64_t& seed, const std::string& help);

// Adds --env.KEY for every environment option; given values land in `out`.
void add_env_option_flags(CLI::App& cmd, std::map<std::string, std::string>& out);

}  // namespace exac::tools
