#include <fmt/format.h>
#include <pthread.h>
#include <spawn.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "src/common/stop_signals.hpp"
#include "src/io/config.hpp"
#include "src/io/suggest.hpp"
#include "src/rl/seeds.hpp"
#include "tools/commands.hpp"

namespace exac::tools {
namespace {
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
std::atomic<bool> g_handled{false};  // install_stop_handlers was called
}  // namespace

void start_stop_signal_thread() {
  const sigset_t set = stop_signal_set();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);  // inherited by every thread created from here on
  std::thread([set] {
    while (true) {
      int sig = 0;
      if (sigwait(&set, &sig) != 0) continue;
      if (g_handled.load()) {
        g_signal.store(sig);
        g_stop.store(true);
        continue;
      }
      end_by_default_action(sig);  // no command asked for it
    }
  }).detach();
}

const std::atomic<bool>& install_stop_handlers() {
  g_handled.store(true);
  return g_stop;
}

SpawnAttributes::SpawnAttributes() {
  posix_spawnattr_init(&attr_);
  sigset_t none;
  sigemptyset(&none);
  posix_spawnattr_setsigmask(&attr_, &none);
  posix_spawnattr_setflags(&attr_, POSIX_SPAWN_SETSIGMASK);
}

SpawnAttributes::~SpawnAttributes() { posix_spawnattr_destroy(&attr_); }

int stop_signal() { return g_signal.load(); }

namespace {
double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

double plain_progress_interval() {
  const char* text = std::getenv("EXAC_PROGRESS_SECONDS");
  if (text == nullptr || *text == '\0') return 5.0;
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (*end != '\0' || !(v >= 0) || v > 86400)
    throw io::UsageError(std::string("EXAC_PROGRESS_SECONDS must be a number of seconds in [0, 86400], got '") +
                         text + "'");
  return v;
}

ProgressLine::ProgressLine(std::string what)
    : what_(std::move(what)),
      tty_(::isatty(STDERR_FILENO) != 0),
      interval_(tty_ ? 0.2 : plain_progress_interval()),
      started_(now_s()),
      last_(started_) {}

ProgressLine::~ProgressLine() {
  if (live_) std::fputc('\n', stderr);
}

void ProgressLine::update(int64_t done, int64_t total, double work) {
  const double t = now_s(), elapsed = t - started_;
  const bool last = done >= total;
  // The first line is due after one interval: work that ends sooner says nothing.
  if (!printed_ && t - started_ < interval_) return;
  if (printed_ && t - last_ < interval_ && !last) return;
  printed_ = true;
  last_ = t;
  const double share = work >= 0 ? std::min(1.0, work)
                                  : static_cast<double>(done) / static_cast<double>(std::max<int64_t>(total, 1));
  const double eta = share > 0 ? elapsed * (1.0 - share) / share : -1;
  // With a share of the work, the count is of units that end together (episodes): shown after it.
  const std::string count = work >= 0 ? fmt::format("{:.0f}% ({}/{} finished)", 100.0 * share, done, total)
                                      : fmt::format("{}/{} ({:.0f}%)", done, total, 100.0 * share);
  const std::string text = fmt::format("{}: {}, {:.1f} s elapsed{}", what_, count, elapsed,
                                       eta >= 0 && !last ? fmt::format(", about {:.0f} s left", eta) : std::string());
  if (tty_) {
    fmt::print(stderr, "\r{}\x1b[K", text);
    live_ = !last;
    if (last) std::fputc('\n', stderr);
  } else {
    fmt::print(stderr, "{}\n", text);
  }
  std::fflush(stderr);
}

void StageProgress::update(const std::string& stage, int64_t done, int64_t total, double work) {
  if (!line_ || stage != stage_) {
    line_.reset();  // ends the last stage's live line first
    line_ = std::make_unique<ProgressLine>(stage);
    stage_ = stage;
  }
  line_->update(done, total, work);
}

CLI::Option* add_seed_option(CLI::App& cmd, uint64_t& seed, const std::string& help) {
  return cmd
      .add_option_function<std::string>(
          "--seed",
          [&seed](const std::string& text) {
            errno = 0;
            char* end = nullptr;
            const long long v = std::strtoll(text.c_str(), &end, 10);
            if (text.empty() || *end != '\0' || errno == ERANGE || v < 0 ||
                static_cast<unsigned long long>(v) > rl::kMaxEpisodeSeed)
              throw CLI::ValidationError("--seed must be an integer in [0, " + std::to_string(rl::kMaxEpisodeSeed) +
                                         "], got '" + text + "'");
            seed = static_cast<uint64_t>(v);
          },
          help)
      ->type_name("INT")
      ->default_str(std::to_string(seed));
}

std::string unknown_option_message(const CLI::App& cmd, const std::string& word) {
  const std::string name = word.substr(0, word.find('='));  // --key=value
  std::vector<std::string> options, env_options;
  for (const auto* opt : cmd.get_options())
    for (const auto& l : opt->get_lnames()) {
      options.push_back("--" + l);
      if (l.rfind("env.", 0) == 0) env_options.push_back("--" + l);
    }
  std::string hint = io::did_you_mean(name, options);
  if (hint.empty() && name.rfind("--env.", 0) == 0 && !env_options.empty()) {
    hint = "; environment options:";
    for (const auto& o : env_options) hint += " " + o;
  }
  return fmt::format("unknown option '{}' for exac {}{} (see exac {} --help)", name, cmd.get_name(), hint,
                     cmd.get_name());
}

void add_env_option_flags(CLI::App& cmd, std::map<std::string, std::string>& out) {
  for (const auto& f : io::config_fields()) {
    if (f.key.rfind("env.", 0) != 0 || f.key == "env.name") continue;
    const std::string key = f.key.substr(4);
    cmd.add_option_function<std::string>(
           "--" + f.key, [&out, key](const std::string& v) { out[key] = v; }, f.help)
        ->type_name("VALUE")
        ->group("Environment options");
  }
}

}  // namespace exac::tools
