#pragma once
// A training run opened from what a front end was given: a fresh run from a
// config and overrides, or a resumed one from its directory's latest.pt, with
// the directory's lock held. exac train (tools/cmd_train.cpp) and exac.train
// (src/python/train.cpp) both start here, so that a rule about what may be
// combined lives in one place. No LibTorch here.
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "src/io/files.hpp"
#include "src/rl/trainer.hpp"

namespace exac::rl {

// How the front end spells each part of a request in its messages.
struct RunArgNames {
  std::string out = "--out", resume = "--resume", config = "--config", episodes = "--episodes";
};

struct RunRequest {
  std::vector<std::string> configs;              // TOML files; more than one is refused
  std::string out;                               // a fresh run's directory
  std::string resume;                            // or the run directory to continue
  std::map<std::string, std::string> overrides;  // config keys (env options as env.KEY) -> text
  RunArgNames names;
  // Called once the trainer is built and before a fresh run's directory is
  // made, so that what fails here leaves nothing (exac train opens --report).
  std::function<void()> before_directory;
};

struct OpenRun {
  std::unique_ptr<io::DirectoryLock> lock;  // held to the run's end
  std::unique_ptr<Trainer> trainer;
  std::string dir;
  bool resuming = false;
  std::vector<std::pair<std::string, std::string>> unused;  // (override, why it has no effect)
};

// defaults < config file < overrides for a fresh run; with resume, the run's
// saved config and only train.episodes may change. Throws io::UsageError for
// a request that cannot be (naming the part by its spelling), std::runtime_error
// for a directory without latest.pt or in use. Nothing is written before the
// lock is taken, and a fresh run's directory is checked first
// (RunDirectory::check_fresh).
OpenRun open_run(const RunRequest& request);

}  // namespace exac::rl
