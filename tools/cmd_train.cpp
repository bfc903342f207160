// exac train: train an agent from a config, or resume a run.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "src/io/files.hpp"
#include "src/io/run_files.hpp"
#include "src/rl/open_run.hpp"
#include "src/rl/run_directory.hpp"
#include "src/rl/trainer.hpp"
#include "tools/commands.hpp"

namespace exac::tools {
namespace {

std::string clock_text(double s) {
  if (!(s >= 0) || s > 1e7) return "--:--";
  const auto t = static_cast<int64_t>(s);
  return t >= 3600 ? fmt::format("{}:{:02}:{:02}", t / 3600, t / 60 % 60, t % 60)
                   : fmt::format("{:02}:{:02}", t / 60, t % 60);
}

// Console progress: a live line on a terminal, periodic plain lines otherwise.
class ProgressSink : public rl::TrainerSink {
 public:
  // max_env_steps > 0: the run also stops at that many env steps, and the line counts them, with
  // the ETA of whichever budget ends first.
  ProgressSink(int64_t target, int64_t max_env_steps)
      : tty_(::isatty(STDOUT_FILENO) != 0), target_(target), max_steps_(max_env_steps) {
    every_ = std::max<int64_t>(1, target / 20);
    every_steps_ = std::max<int64_t>(1, max_env_steps / 20);
  }
  void on_eval(const rl::EvalRecord& r, const rl::Trainer& /*trainer*/) override {
    end_line();
    fmt::print("greedy eval at episode {}: mean reward {:.4g} +- {:.4g}{}\n", r.episode, r.mean_reward, r.std_reward,
               r.improved ? " (best so far, saved best.pt)" : "");
    std::fflush(stdout);
  }
  void on_switch(const rl::SwitchRecord& r) override {
    if (!r.switched) return;
    end_line();
    fmt::print("mode switch at episode {}: {} -> {} ({:.1f} vs {:.1f})\n", r.episode,
               models::path_mode_name(r.current), models::path_mode_name(r.other),
               r.other_mean, r.current_mean);
    std::fflush(stdout);
  }
  void on_iteration(const rl::Trainer& trainer) override {
    const auto p = trainer.progress();
    samples_.push_back({p.wall_s, p.episodes, p.env_steps});
    while (samples_.size() > 2 && p.wall_s - samples_[1].wall_s > kEtaWindowS) samples_.pop_front();
    const auto now = std::chrono::steady_clock::now();
    if (tty_) {
      if (now - last_ < std::chrono::milliseconds(200)) return;
      last_ = now;
      fmt::print("\r{}\x1b[K", line(p));  // clear what a longer line left
      live_ = true;
    } else {
      const bool steps_due = max_steps_ > 0 && p.env_steps >= next_steps_;
      if (p.episodes < next_ && !steps_due) return;
      while (next_ <= p.episodes) next_ += every_;
      while (max_steps_ > 0 && next_steps_ <= p.env_steps) next_steps_ += every_steps_;
      fmt::print("{}\n", line(p));
    }
    std::fflush(stdout);
  }
  void end_line() {
    if (live_) fmt::print("\n");
    live_ = false;
  }

 private:
  // ETA from the episode rate of the last kEtaWindowS seconds: episodes
  // lengthen as the agent learns, so the rate since the start overestimates it.
  std::string line(const rl::Progress& p) const {
    const double rate = p.wall_s > 0 ? p.env_steps / p.wall_s : 0.0;
    const auto& [t0, e0, s0] = samples_.front();
    const double episodes_per_s = p.wall_s > t0 && p.episodes > e0 ? (p.episodes - e0) / (p.wall_s - t0) : 0.0;
    double eta = episodes_per_s > 0 ? (p.target_episodes - p.episodes) / episodes_per_s : -1;
    if (max_steps_ > 0 && p.wall_s > t0 && p.env_steps > s0) {
      const double by_steps =
          std::max(0.0, (max_steps_ - p.env_steps) * (p.wall_s - t0) / (p.env_steps - s0));
      eta = eta < 0 ? by_steps : std::min(eta, by_steps);
    }
    // Episodes end inside an update, several at once with many envs, and the
    // run stops at the first update after the target: the count can pass it.
    std::string count = p.episodes <= p.target_episodes
                            ? fmt::format("episode {}/{}", p.episodes, p.target_episodes)
                            : fmt::format("episode {} (target {} reached)", p.episodes, p.target_episodes);
    if (max_steps_ > 0)
      count = fmt::format("env steps {}/{} | episode {}", p.env_steps, max_steps_, p.episodes);
    const std::string reward =
        p.episodes > 0 ? fmt::format("sampled reward (mean of last {}) {:.4g}", std::min<int64_t>(20, p.episodes),
                                     p.recent_mean)
                       : std::string("no episode has ended yet");
    const bool done = p.episodes >= p.target_episodes || (max_steps_ > 0 && p.env_steps >= max_steps_);
    return fmt::format("{} | {} | {:.0f} env steps/s | {} elapsed | ETA {}", count, reward, rate,
                       clock_text(p.wall_s), clock_text(done ? 0.0 : eta));
  }
  static constexpr double kEtaWindowS = 30.0;
  struct Sample {
    double wall_s;
    int64_t episodes, env_steps;
  };
  std::deque<Sample> samples_;  // at each iteration
  bool tty_;
  int64_t target_, max_steps_, every_, next_ = 1;  // plain lines: the first once an episode has ended,
  int64_t every_steps_ = 1, next_steps_ = 1;       // and every 5% of max_env_steps
  bool live_ = false;
  std::chrono::steady_clock::time_point last_{};
};

// --report FILE: one JSON object per periodic evaluation, flushed at once, so
// that a driver (tools/tune.py's pruner) can follow a run as it trains.
class ReportSink : public rl::TrainerSink {
 public:
  explicit ReportSink(const std::string& path) : path_(path), out_(path, std::ios::app) {
    if (!out_) throw std::runtime_error("cannot write report file '" + path + "'");
  }
  void on_eval(const rl::EvalRecord& r, const rl::Trainer& /*trainer*/) override {
    out_ << nlohmann::json{{"episode", r.episode},
                           {"env_steps", r.env_steps},
                           {"mean_reward", r.mean_reward},
                           {"std_reward", r.std_reward}}
                .dump()
         << std::endl;
    if (!out_) throw std::runtime_error("cannot write report file '" + path_ + "'");
  }

 private:
  std::string path_;
  std::ofstream out_;
};

struct TrainOpts {
  std::vector<std::string> configs;  // given once; more is refused
  std::string out, resume, report;
  std::map<std::string, std::string> given;
  std::map<std::string, std::string> env_options;
};

// The closing lines: what was done and where it is; the exit code.
int report_outcome(const rl::Trainer& trainer, rl::Trainer::Outcome outcome, const rl::RunDirectory& run_dir,
                   const std::string& dir) {
  const auto p = trainer.progress();
  if (outcome == rl::Trainer::Outcome::kInterrupted) {
    const int sig = stop_signal();
    fmt::print(stderr,
               "exac: interrupted by {} at episode {}; checkpoint {} written; continue with: exac train "
               "--resume {}\n",
               sig == SIGTERM ? "SIGTERM" : "SIGINT", p.episodes, run_dir.path(io::run_files::kLatest), dir);
    return 128 + (sig ? sig : SIGINT);
  }
  fmt::print("{} after {} episodes, {} env steps, {:.1f} s ({:.0f} env steps/s)\n",
             outcome == rl::Trainer::Outcome::kReachedStopReward ? "reached train.stop_reward" : "finished",
             p.episodes, p.env_steps, p.wall_s, p.wall_s > 0 ? p.env_steps / p.wall_s : 0.0);
  if (p.evals > 0) fmt::print("evaluation: best mean reward {:.4g}, last {:.4g}\n", p.best_eval, p.last_eval);
  if (p.comparisons > 0)
    fmt::print("modes: {} comparisons, {} switches, now {}\n", p.comparisons, p.switches,
               models::path_mode_name(p.mode));
  fmt::print("checkpoint: {}\n", run_dir.path(io::run_files::kLatest));
  if (std::filesystem::exists(run_dir.path(io::run_files::kBest)))
    fmt::print("best:       {}\n", run_dir.path(io::run_files::kBest));
  fmt::print("metrics:    {}\nsummary:    {}\n", run_dir.path(io::run_files::kMetrics),
             run_dir.path(io::run_files::kSummary));
  return 0;
}

// exac train's work once its flags are parsed: a new or resumed run to its end.
int run_train(const TrainOpts& o) {
  // Checked and opened before the run directory, so that a bad path leaves nothing behind.
  if (!o.report.empty()) io::check_append_file(o.report, "--report");
  rl::RunRequest request;
  request.configs = o.configs;
  request.out = o.out;
  request.resume = o.resume;
  request.overrides = o.given;
  for (const auto& [key, v] : o.env_options) request.overrides["env." + key] = v;
  std::unique_ptr<ReportSink> report;
  request.before_directory = [&] {
    if (!o.report.empty()) report = std::make_unique<ReportSink>(o.report);
  };
  rl::OpenRun run = rl::open_run(request);
  for (const auto& [key, why] : run.unused)
    fmt::print(stderr, "exac: warning: --{} has no effect: {}\n", key, why);
  auto& trainer = run.trainer;
  const std::string& dir = run.dir;
  const bool resuming = run.resuming;
  rl::RunDirectory run_dir(dir, *trainer, resuming);
  ProgressSink progress(trainer->progress().target_episodes, trainer->config().train.max_env_steps);
  trainer->add_sink(&run_dir);
  trainer->add_sink(&progress);
  if (report) trainer->add_sink(report.get());
  const auto& c = trainer->config();
  const auto start = trainer->progress();
  fmt::print(
      "{} {} ({}) on {} with {}, seed {}: episodes {} -> {}{}; writing {}\n",
      resuming ? "resuming" : "training", c.model.kind, c.train.algorithm, c.env.name,
      io::algorithm_of(c.train) == io::Algorithm::kEpisodic ? std::string("1 env")
                                                            : fmt::format("{} envs", c.train.num_envs),
      c.train.seed, start.episodes, start.target_episodes,
      c.train.max_env_steps > 0 ? fmt::format(" or {} env steps", c.train.max_env_steps) : std::string(),
      dir);
  std::fflush(stdout);
  const auto& stop = install_stop_handlers();
  const auto outcome = trainer->run(&stop);
  progress.end_line();
  run_dir.finish(*trainer, outcome);
  return report_outcome(*trainer, outcome, run_dir, dir);
}

}  // namespace

Command add_train(CLI::App& app) {
  auto* cmd = app.add_subcommand("train", "Train an agent; writes a run directory");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // the last one wins
  auto o = std::make_shared<TrainOpts>();
  cmd->add_option("--config", o->configs, "TOML config ([env], [model], [train]); see models/configs/")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out, "run directory to create (must not hold a run already)");
  cmd->add_option("--resume", o->resume, "continue the run in this directory from its latest.pt")
      ->check(CLI::ExistingDirectory);
  cmd->add_option(
      "--report", o->report,
      "append one JSON line per periodic evaluation to this file: episode, env_steps, mean_reward, "
      "std_reward");
  cmd->add_option_function<std::string>(
         "--env", [o](const std::string& v) { o->given["env.name"] = v; }, "environment (see exac envs)")
      ->default_str(io::Config{}.env.name);
  cmd->add_option_function<std::string>(
         "--episodes", [o](const std::string& v) { o->given["train.episodes"] = v; },
         "training episodes (same as --train.episodes)")
      ->type_name("INT")
      ->default_str(std::to_string(io::Config{}.train.episodes));
  cmd->add_option_function<std::string>(
         "--seed", [o](const std::string& v) { o->given["train.seed"] = v; }, "seed (same as --train.seed)")
      ->type_name("INT")
      ->default_str(std::to_string(io::Config{}.train.seed));
  cmd->add_flag_function(
      "--amp", [o](int64_t) { o->given["train.amp"] = "true"; },
      "mixed precision (same as --train.amp true): bf16 autocast on CPU, fp16 with loss scaling on CUDA");
  cmd->add_flag_function(
      "--tensorboard", [o](int64_t) { o->given["train.tensorboard"] = "true"; },
      "TensorBoard scalars in the run directory (same as --train.tensorboard true; docs/tensorboard.md)");
  cmd->add_option_function<std::string>(
         "--device", [o](const std::string& v) { o->given["train.device"] = v; },
         "cpu | cuda (same as --train.device)")
      ->default_str("cpu");
  for (const auto& f : io::config_fields()) {
    if (f.key.rfind("env.", 0) == 0 && f.key != "env.name") continue;
    const std::string key = f.key;
    const char* type = f.type == io::FieldType::kInt      ? "INT"
                       : f.type == io::FieldType::kDouble ? "FLOAT"
                       : f.type == io::FieldType::kBool   ? "BOOL"
                                                          : "TEXT";
    cmd->add_option_function<std::string>(
           "--" + key, [o, key](const std::string& v) { o->given[key] = v; }, f.help)
        ->type_name(type)
        ->default_str(f.default_text)
        ->group("Config overrides");
  }
  add_env_option_flags(*cmd, o->env_options);
  cmd->footer(
      "Precedence: built-in defaults < --config file < flags. With --resume, only --episodes may be "
      "given (to extend the run).\nOn SIGINT or SIGTERM the run writes latest.pt and exits; resume "
      "it with --resume.");

  return {cmd, [o]() { return run_train(*o); }};
}

}  // namespace exac::tools
