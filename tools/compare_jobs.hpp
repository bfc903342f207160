#pragma once
// exac compare's job pool: every run (config x seed) is trained, or resumed,
// then evaluated, as child `exac` processes, --jobs at a time. A run is done
// when DIR/eval.json exists, so an interrupted comparison resumes.
#include <atomic>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace exac::tools {

struct CompareRun {
  std::string label, config;
  int64_t seed = 0;
  std::string dir, log;  // runs/LABEL-seedS and its log
  bool done() const;
};

struct CompareJobs {
  std::string exe, env;  // the exac executable; the environment of every run
  int64_t train_episodes = 0, eval_episodes = 0, jobs = 1;
  int64_t train_steps = 0;  // > 0: an equal budget of env steps instead of episodes
  uint64_t eval_seed = 0;
  std::vector<std::pair<std::string, std::string>> overrides;  // --set KEY=VALUE: every run's config
};

// Runs what is left of every run. Returns true when all are done, false
// when stop was set (children get SIGTERM and checkpoint). Throws
// std::runtime_error naming the run and its log when one fails.
bool run_compare_jobs(const std::vector<CompareRun>& runs, const CompareJobs& jobs,
                      const std::atomic<bool>& stop);

// The executable of this process (/proc/self/exe).
std::string self_exe();

}  // namespace exac::tools
