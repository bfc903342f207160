#include "tools/compare_slurm.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "src/io/config.hpp"
#include "src/io/files.hpp"
#include "src/io/run_files.hpp"
#include "tools/signals.hpp"

extern char** environ;

namespace exac::tools {
namespace fs = std::filesystem;
using nlohmann::json;

// tasks.json's fields: one mapping each way, so that the writer and the
// task read the same names (nlohmann finds these by argument-dependent lookup).
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(CompareRun, label, config, seed, dir, log)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(CompareJobs, exe, env, train_episodes, eval_episodes, train_steps,
                                   eval_seed, overrides)

namespace {

struct Captured {
  int rc = -1;  // exit status; 128 + signal when killed
  std::string out, err;
};

// Runs a program found on PATH, collecting its standard output and error.
Captured capture(const std::vector<std::string>& args) {
  int out_pipe[2], err_pipe[2];
  if (::pipe(out_pipe) != 0 || ::pipe(err_pipe) != 0)
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, err_pipe[1], STDERR_FILENO);
  for (int fd : {out_pipe[0], out_pipe[1], err_pipe[0], err_pipe[1]})
    posix_spawn_file_actions_addclose(&actions, fd);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const SpawnAttributes attributes;
  const int rc = posix_spawnp(&pid, argv[0], &actions, attributes.get(), argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  Captured c;
  if (rc != 0) {
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    throw std::runtime_error("cannot start " + args[0] + ": " + std::strerror(rc));
  }
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  std::string* sinks[2] = {&c.out, &c.err};
  int open = 2;
  char buffer[4096];
  while (open > 0) {
    if (::poll(fds, 2, -1) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      const ssize_t n = ::read(fds[i].fd, buffer, sizeof buffer);
      if (n > 0) {
        sinks[i]->append(buffer, static_cast<size_t>(n));
      } else if (n == 0 || errno != EINTR) {
        ::close(fds[i].fd);
        fds[i].fd = -1;
        --open;
      }
    }
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  c.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return c;
}

// A tool's error output as one line: its non-empty lines joined by "; ",
// without its own name and its "Try ... --help" hint.
std::string one_line(const std::string& text, const std::string& tool) {
  std::string line, out;
  std::istringstream in(text);
  while (std::getline(in, line)) {
    for (const std::string& prefix : {tool + ": error: ", tool + ": "})
      if (line.rfind(prefix, 0) == 0) line.erase(0, prefix.size());
    if (line.empty() || line.rfind("Try \"", 0) == 0) continue;
    out += (out.empty() ? "" : "; ") + line;
  }
  return out.empty() ? "no message" : out;
}

bool on_path(const std::string& tool) {
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path ? path : "");
  std::string d;
  while (std::getline(dirs, d, ':'))
    if (!d.empty() && ::access((d + "/" + tool).c_str(), X_OK) == 0) return true;
  return false;
}

// A single-quoted shell word.
std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string absolute(const std::string& p) { return fs::absolute(p).lexically_normal().string(); }

struct Slurm {
  std::string dir, name;  // OUT/slurm; the job name every task of this comparison carries
};

// Every queued or running task of this comparison: run index -> array job id.
std::map<size_t, std::string> queued(const Slurm& s) {
  const auto c = capture({"squeue", "--me", "-h", "-r", "--name=" + s.name, "-o", "%F %K %T"});
  if (c.rc != 0) throw std::runtime_error("squeue failed: " + one_line(c.err, "squeue"));
  std::map<size_t, std::string> tasks;
  std::istringstream in(c.out);
  std::string job, task, state;
  while (in >> job >> task >> state) {
    char* end = nullptr;
    const unsigned long k = std::strtoul(task.c_str(), &end, 10);
    if (*end == '\0') tasks[k] = job;
  }
  return tasks;
}

// sbatch of one array job holding `tasks`; returns its id. jobs.json records it.
std::string submit(const Slurm& s, const std::vector<size_t>& tasks, const std::vector<std::string>& words) {
  std::string array;
  for (size_t k : tasks) array += (array.empty() ? "" : ",") + std::to_string(k);
  std::vector<std::string> args = {"sbatch",
                                   "--parsable",
                                   "--array=" + array,
                                   "--job-name=" + s.name,
                                   "--output=" + s.dir + "/%A_%a.out",
                                   "--cpus-per-task=1"};
  args.insert(args.end(), words.begin(), words.end());
  args.push_back(s.dir + "/task.sh");
  const auto c = capture(args);
  const std::string id = c.out.substr(0, c.out.find_first_of(";\n"));
  if (c.rc != 0 || id.empty() || id.find_first_not_of("0123456789") != std::string::npos)
    throw std::runtime_error("sbatch could not submit the comparison's tasks: " + one_line(c.err, "sbatch"));
  const std::string path = s.dir + "/jobs.json";
  json log =
      fs::exists(path) ? json::parse(io::read_file(path)) : json{{"name", s.name}, {"jobs", json::array()}};
  log["jobs"].push_back({{"job", id}, {"tasks", tasks}});
  io::write_file_atomic(path, log.dump(2) + "\n");
  return id;
}

// When a run's checkpoint last changed (its progress); 0 without one.
int64_t progress_of(const CompareRun& r) {
  std::error_code ec;
  const auto t = fs::last_write_time(r.dir + "/" + io::run_files::kLatest, ec);
  return ec ? 0 : static_cast<int64_t>(t.time_since_epoch().count());
}

// tasks.json: what every task needs, with absolute paths (tasks may start in another directory).
void write_manifest(const Slurm& s, const std::vector<CompareRun>& runs, const CompareJobs& j) {
  json m = j;  // every setting but jobs (a task runs one run)
  m["runs"] = json::array();
  for (CompareRun r : runs) {
    r.config = absolute(r.config);
    r.dir = absolute(r.dir);
    r.log = absolute(r.log);
    m["runs"].push_back(r);
  }
  io::write_file_atomic(s.dir + "/tasks.json", m.dump(2) + "\n");
  // A task that fails with an error of its own (not a signal: a cancelled,
  // preempted or timed-out task is resubmitted) leaves failed.TASK.
  const std::string script = fmt::format(
      "#!/bin/sh\n"
      "# Written by exac compare --launcher slurm: one run of the comparison per array task.\n"
      "{} compare-task {} \"$SLURM_ARRAY_TASK_ID\"\n"
      "rc=$?\n"
      "if [ $rc -ne 0 ] && [ $rc -lt 128 ]; then echo \"$rc $SLURM_ARRAY_JOB_ID\" "
      ">{}/failed.\"$SLURM_ARRAY_TASK_ID\"; fi\n"
      "exit $rc\n",
      quoted(j.exe), quoted(s.dir + "/tasks.json"), quoted(s.dir));
  io::write_file_atomic(s.dir + "/task.sh", script);
  ::chmod((s.dir + "/task.sh").c_str(), 0755);
}

// Sleeps `seconds`, waking early when stop is set; false when it was.
bool pause(double seconds, const std::atomic<bool>& stop) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    if (stop.load()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return !stop.load();
}

}  // namespace

std::vector<std::string> split_words(const std::string& text, const std::string& what) {
  std::vector<std::string> words;
  std::string word;
  bool in_word = false;
  char quote = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quote == '\'') {
      if (c == '\'')
        quote = 0;
      else
        word += c;
    } else if (quote == '"') {
      if (c == '"')
        quote = 0;
      else if (c == '\\' && i + 1 < text.size() && (text[i + 1] == '"' || text[i + 1] == '\\'))
        word += text[++i];
      else
        word += c;
    } else if (c == '\'' || c == '"') {
      quote = c;
      in_word = true;
    } else if (c == '\\' && i + 1 < text.size()) {
      word += text[++i];
      in_word = true;
    } else if (std::isspace(static_cast<unsigned char>(c))) {
      if (in_word) words.push_back(word);
      word.clear();
      in_word = false;
    } else {
      word += c;
      in_word = true;
    }
  }
  if (quote != 0)
    throw io::UsageError(what + " has an unterminated " + std::string(1, quote) + " quote: " + text);
  if (in_word) words.push_back(word);
  return words;
}

bool run_slurm_jobs(const std::string& out, const std::vector<CompareRun>& runs, const CompareJobs& j,
                    const SlurmLaunch& launch, const std::atomic<bool>& stop) {
  const auto words = split_words(launch.args, "--slurm-args");
  for (const std::string tool : {"sbatch", "squeue"})
    if (!on_path(tool))
      throw io::UsageError(
          "--launcher slurm needs Slurm's " + tool +
          " on PATH and finds none (run it on a cluster's login node, or use --launcher local)");
  Slurm s{absolute(out) + "/slurm", ""};
  fs::create_directories(s.dir);
  const io::DirectoryLock lock(s.dir);  // one driver per comparison: no task is submitted twice
  s.name = fmt::format("exac-compare-{:08x}", io::crc32(s.dir.data(), s.dir.size()));
  write_manifest(s, runs, j);

  // This call tries failed runs again (as a local comparison does).
  for (size_t k = 0; k < runs.size(); ++k) fs::remove(s.dir + "/failed." + std::to_string(k));
  std::map<size_t, std::string> job_of = queued(s);  // run -> the array job it is queued or running in
  if (!job_of.empty())
    fmt::print("compare: {} Slurm tasks of an earlier call are queued or running; waiting for them\n",
               job_of.size());
  std::vector<size_t> left;
  for (size_t k = 0; k < runs.size(); ++k)
    if (!runs[k].done() && !job_of.count(k)) left.push_back(k);
  std::map<size_t, int64_t> attempts, progress;
  auto send = [&](const std::vector<size_t>& tasks) {
    if (tasks.empty()) return;
    const std::string id = submit(s, tasks, words);
    for (size_t k : tasks) {
      job_of[k] = id;
      progress[k] = progress_of(runs[k]);
    }
    fmt::print("compare: submitted {} tasks as Slurm job {} (squeue --me --name {}; output in {})\n",
               tasks.size(), id, s.name, s.dir);
    std::fflush(stdout);
  };
  send(left);
  if (job_of.empty()) return true;
  if (!launch.wait) {
    fmt::print(
        "compare: not waiting (--no-wait); rerun the same command to wait for the tasks and build the "
        "tables\n");
    return false;
  }
  size_t finished = 0;
  for (const auto& r : runs) finished += r.done();
  int squeue_failures = 0;
  while (!job_of.empty()) {
    if (!pause(launch.poll_s, stop)) {
      fmt::print(
          stderr,
          "exac: stopped waiting; the Slurm tasks go on (squeue --me --name {0}): rerun the same command "
          "to collect them, or cancel them with scancel --me --name {0}\n",
          s.name);
      return false;
    }
    std::map<size_t, std::string> now;
    try {
      now = queued(s);
      squeue_failures = 0;
    } catch (const std::runtime_error& e) {
      if (++squeue_failures < 3) continue;  // a controller restarting: try again next poll
      throw std::runtime_error(
          std::string(e.what()) +
          " three times in a row; the tasks may still run: rerun the same command to collect "
          "them");
    }
    std::vector<size_t> again;
    for (auto it = job_of.begin(); it != job_of.end();) {
      const auto [k, job] = *it;
      if (now.count(k)) {
        it->second = now.at(k);
        ++it;
        continue;
      }
      const CompareRun& r = runs[k];
      const std::string output = fmt::format("{}/{}_{}.out", s.dir, job, k);
      if (r.done()) {
        fmt::print("done: {} seed {} ({}/{})\n", r.label, r.seed, ++finished, runs.size());
        std::fflush(stdout);
      } else if (const std::string mark = s.dir + "/failed." + std::to_string(k); fs::exists(mark)) {
        int rc = 0;
        std::istringstream(io::read_file(mark)) >> rc;
        throw std::runtime_error(
            fmt::format("run {} (seed {}) failed on Slurm (exit {}); see {} and {} (the other tasks go on; "
                        "rerun the same "
                        "command once it is fixed)",
                        r.label, r.seed, rc, output, r.log));
      } else {
        // Cancelled, preempted, timed out or lost with its node: resubmit;
        // give up after `retries` ends in a row without a new checkpoint.
        const int64_t p = progress_of(r);
        if (p != progress[k]) attempts[k] = 0;
        if (++attempts[k] > launch.retries)
          throw std::runtime_error(fmt::format(
              "run {} (seed {}) ended on Slurm without finishing {} times in a row without progress; see {}",
              r.label, r.seed, attempts[k], output));
        again.push_back(k);
      }
      it = job_of.erase(it);
    }
    if (!again.empty())
      fmt::print("compare: {} tasks ended unfinished (cancelled, preempted or timed out); resubmitting\n",
                 again.size());
    send(again);
  }
  return true;
}

bool run_slurm_task(const std::string& manifest, int64_t index, const std::atomic<bool>& stop) {
  const json m = json::parse(io::read_file(manifest));
  const auto& all = m.at("runs");
  if (index < 0 || index >= static_cast<int64_t>(all.size()))
    throw io::UsageError(
        fmt::format("task {} is not a run of {} (0 to {})", index, manifest, all.size() - 1));
  const auto& r = all.at(static_cast<size_t>(index));
  const CompareRun run = r.get<CompareRun>();
  CompareJobs j = m.get<CompareJobs>();
  j.jobs = 1;
  return run_compare_jobs({run}, j, stop);
}

}  // namespace exac::tools
