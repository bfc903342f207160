#include "tools/compare_jobs.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "src/io/files.hpp"
#include "src/io/run_files.hpp"
#include "tools/signals.hpp"

extern char** environ;

namespace exac::tools {
namespace fs = std::filesystem;
namespace {

// stdout to `out`, stderr to `log` (appended; the same file when they are equal).
pid_t spawn(const std::vector<std::string>& args, const std::string& out, const std::string& log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  if (out == log)
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  else
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const SpawnAttributes attributes;
  const int rc = posix_spawn(&pid, argv[0], &actions, attributes.get(), argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot start " + args[0] + ": " + std::strerror(rc));
  return pid;
}

// Training episodes when the budget is in env steps: more than any run reaches.
constexpr int64_t kUnboundedEpisodes = 1000000000;

// The command a run needs next: train (or resume), then evaluate.
std::vector<std::string> next_step(const CompareRun& r, const CompareJobs& j) {
  const std::string episodes = std::to_string(j.train_steps > 0 ? kUnboundedEpisodes : j.train_episodes);
  const bool trained = fs::exists(r.dir + "/" + io::run_files::kSummary) && [&] {
    const auto s = nlohmann::json::parse(io::read_file(r.dir + "/" + io::run_files::kSummary));
    return s.value("status", "") != "interrupted";
  }();
  if (!trained && fs::exists(r.dir + "/" + io::run_files::kLatest))
    return {j.exe, "train", "--resume", r.dir, "--episodes", episodes};
  if (!trained) {
    // A run directory without a checkpoint holds nothing worth keeping.
    std::error_code ec;
    fs::remove_all(r.dir, ec);
    std::vector<std::string> args = {j.exe,
            "train",
            "--config",
            r.config,
            "--env",
            j.env,
            "--seed",
            std::to_string(r.seed),
            "--episodes",
            episodes,
            "--train.max_env_steps",
            std::to_string(j.train_steps),
            "--train.stop_reward",
            "0",
            "--train.threads",
            "1",
            "--train.update_threads",
            "1",
            "--out",
            r.dir};
    for (const auto& [key, value] : j.overrides) args.insert(args.end(), {"--" + key, value});
    return args;
  }
  return {j.exe,          "evaluate",
          "--checkpoint", r.dir + "/" + io::run_files::kLatest,
          "--episodes",   std::to_string(j.eval_episodes),
          "--seed",       std::to_string(j.eval_seed),
          "--json"};
}

}  // namespace

bool CompareRun::done() const { return fs::exists(dir + "/" + io::run_files::kCompareEval); }

std::string self_exe() {
  std::error_code ec;
  const auto p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the exac executable: " + ec.message());
  return p.string();
}

bool run_compare_jobs(const std::vector<CompareRun>& runs, const CompareJobs& j,
                      const std::atomic<bool>& stop) {
  std::map<pid_t, size_t> active;
  std::vector<int> stage(runs.size(), 0);  // 1 training, 2 evaluating
  size_t next = 0, finished = 0;
  bool forwarded = false;
  for (const auto& r : runs) finished += r.done();
  auto launch = [&](size_t k) {
    const auto args = next_step(runs[k], j);
    const bool evaluating = args[1] == "evaluate";
    const std::string target = evaluating ? runs[k].dir + "/" + io::run_files::kCompareEval + ".part" : runs[k].log;
    if (evaluating) std::remove(target.c_str());
    active[spawn(args, target, runs[k].log)] = k;  // an evaluation's JSON alone in its file, its stderr in the log
    stage[k] = evaluating ? 2 : 1;
  };
  while (true) {
    while (!stop.load() && active.size() < static_cast<size_t>(j.jobs) && next < runs.size()) {
      if (!runs[next].done()) launch(next);
      ++next;
    }
    if (active.empty()) break;
    if (stop.load() && !forwarded) {
      // Children checkpoint and exit on SIGTERM; they resume on the next run.
      for (const auto& [p, _] : active) ::kill(p, SIGTERM);
      forwarded = true;
    }
    int status = 0;
    // Polled: a stop signal is taken by a thread of its own and interrupts no waitpid.
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid == 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
    }
    const auto it = active.find(pid);
    if (it == active.end()) continue;
    const size_t k = it->second;
    active.erase(it);
    if (stop.load()) continue;
    if (!(WIFEXITED(status) && WEXITSTATUS(status) == 0)) {
      for (const auto& [p, _] : active) ::kill(p, SIGTERM);
      throw std::runtime_error(
          fmt::format("run {} (seed {}) failed; see {}", runs[k].label, runs[k].seed, runs[k].log));
    }
    if (stage[k] == 2) {
      const std::string eval = runs[k].dir + "/" + io::run_files::kCompareEval;
      fs::rename(eval + ".part", eval);
      fmt::print("done: {} seed {} ({}/{})\n", runs[k].label, runs[k].seed, ++finished, runs.size());
      std::fflush(stdout);
    } else {
      launch(k);  // trained: evaluate next
    }
  }
  return !stop.load();
}

}  // namespace exac::tools
