// exac compare: train every config on every seed, evaluate on the same
// seeds, and lay out the paper's Table 5 (first config against each other).
// Each run is a child `exac train` (one intra-op thread) then `exac
// evaluate`, --jobs at a time; finished runs are kept, so an interrupted
// comparison resumes where it stopped.
#include <fcntl.h>
#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>

#include "envs/rng.hpp"
#include "src/io/config.hpp"
#include "src/io/figures.hpp"
#include "src/io/files.hpp"
#include "src/rl/seeds.hpp"
#include "src/stats/stats.hpp"
#include "tools/commands.hpp"
#include "tools/stats_output.hpp"

extern char** environ;

namespace exac::tools {
namespace fs = std::filesystem;
namespace {

constexpr uint64_t kEvalSeed = rl::kEvaluateSeed;  // every config is evaluated on the same episodes

struct Run {
  std::string label, config;
  int64_t seed = 0;
  std::string dir, log;
  bool done() const { return fs::exists(dir + "/eval.json"); }
};

std::string self_exe() {
  std::error_code ec;
  const auto p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the exac executable: " + ec.message());
  return p.string();
}

pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot start " + args[0] + ": " + std::strerror(rc));
  return pid;
}

// The shell command a run needs next: train (or resume), then evaluate.
std::vector<std::string> next_step(const Run& r, const std::string& exe, const std::string& env,
                                   int64_t train_episodes, int64_t eval_episodes) {
  const bool trained = fs::exists(r.dir + "/summary.json") && [&] {
    const auto s = nlohmann::json::parse(io::read_file(r.dir + "/summary.json"));
    return s.value("status", "") != "interrupted";
  }();
  if (!trained && fs::exists(r.dir + "/latest.pt"))
    return {exe, "train", "--resume", r.dir, "--episodes", std::to_string(train_episodes)};
  if (!trained) {
    // A run directory without a checkpoint holds nothing worth keeping.
    std::error_code ec;
    fs::remove_all(r.dir, ec);
    return {exe,
            "train",
            "--config",
            r.config,
            "--env",
            env,
            "--seed",
            std::to_string(r.seed),
            "--episodes",
            std::to_string(train_episodes),
            "--train.stop_reward",
            "0",
            "--train.threads",
            "1",
            "--train.update_threads",
            "1",
            "--out",
            r.dir};
  }
  return {exe,
          "evaluate",
          "--checkpoint",
          r.dir + "/latest.pt",
          "--episodes",
          std::to_string(eval_episodes),
          "--seed",
          std::to_string(kEvalSeed),
          "--json"};
}

std::vector<double> column(const std::string& csv, const std::string& name) {
  std::istringstream in(io::read_file(csv));
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string h; std::getline(hs, h, ',');) header.push_back(h);
  const auto it = std::find(header.begin(), header.end(), name);
  if (it == header.end()) throw std::runtime_error("'" + csv + "' has no column " + name);
  const size_t k = static_cast<size_t>(it - header.begin());
  std::vector<double> out;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    std::string cell;
    for (size_t j = 0; j <= k && std::getline(ls, cell, ','); ++j) {
    }
    out.push_back(std::stod(cell));
  }
  return out;
}

// Trailing moving average over up to `w` episodes.
std::vector<double> moving_average(const std::vector<double>& x, size_t w) {
  std::vector<double> out(x.size());
  double sum = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    sum += x[i];
    if (i >= w) sum -= x[i - w];
    out[i] = sum / static_cast<double>(std::min(i + 1, w));
  }
  return out;
}

// The first episode (1-based) after which the 20-episode moving average
// stays within 5% of its final value.
int64_t convergence_episode(const std::vector<double>& rewards) {
  const auto ma = moving_average(rewards, 20);
  if (ma.empty()) return 0;
  const double final = ma.back();
  size_t k = ma.size();
  while (k > 0 && std::abs(ma[k - 1] - final) <= 0.05 * std::abs(final)) --k;
  return static_cast<int64_t>(k + 1);
}

double mean_of(const std::vector<double>& x) {
  return x.empty() ? NAN : std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(x.size());
}

}  // namespace

Command add_compare(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "compare", "Train configs over seeds, evaluate on common seeds, and tabulate the paper's Table 5");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  struct Opts {
    std::vector<std::string> configs;
    std::string env = "ChallengingCartPole-v1", out;
    int64_t seeds = 3, train_episodes = 300, eval_episodes = 1000, jobs = 2, bootstrap = 10000;
  };
  auto o = std::make_shared<Opts>();
  cmd->add_option("--configs", o->configs,
                  "two or more TOML configs; the first is compared against each other")
      ->required()
      ->expected(2, 64)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->check(CLI::ExistingFile);
  cmd->add_option("--env", o->env, "environment for every run")->capture_default_str();
  cmd->add_option("--seeds", o->seeds, "training seeds 0 .. S-1 per config")->capture_default_str();
  cmd->add_option("--train-episodes", o->train_episodes, "training episodes per run (no early stop)")
      ->capture_default_str();
  cmd->add_option("--eval-episodes", o->eval_episodes,
                  "greedy evaluation episodes per run, seeded " + std::to_string(kEvalSeed) + " + i")
      ->capture_default_str();
  cmd->add_option("--jobs", o->jobs, "runs at a time (each one intra-op thread)")->capture_default_str();
  cmd->add_option("--bootstrap", o->bootstrap, "bootstrap resamples for the confidence interval")
      ->capture_default_str();
  cmd->add_option("--out", o->out, "output directory (an interrupted comparison resumes in it)")->required();
  cmd->footer(
      "Writes table.md, table.csv, results.json, learning_curves.png and reward_distribution.png (with their "
      "data and gnuplot scripts) and runs/ (one run directory per config and seed). Each run evaluates its "
      "final model (latest.pt).");

  auto run = [o]() -> int {
    if (o->configs.size() < 2)
      throw io::UsageError("--configs needs at least two configs, got " + std::to_string(o->configs.size()));
    if (o->seeds <= 0) throw io::UsageError("--seeds must be > 0, got " + std::to_string(o->seeds));
    if (o->train_episodes <= 0)
      throw io::UsageError("--train-episodes must be > 0, got " + std::to_string(o->train_episodes));
    if (o->eval_episodes <= 1)
      throw io::UsageError("--eval-episodes must be > 1, got " + std::to_string(o->eval_episodes));
    if (o->jobs <= 0) throw io::UsageError("--jobs must be > 0, got " + std::to_string(o->jobs));
    if (o->bootstrap <= 0)
      throw io::UsageError("--bootstrap must be > 0, got " + std::to_string(o->bootstrap));
    std::vector<std::string> labels;
    for (const auto& c : o->configs) {
      io::Config parsed = io::load_config_file(c);  // fail now, not in a child
      io::set_field(parsed, "env.name", o->env);
      parsed.validate();
      const std::string label = fs::path(c).stem().string();
      if (std::find(labels.begin(), labels.end(), label) != labels.end())
        throw io::UsageError("two configs are named '" + label + "'; rename one");
      labels.push_back(label);
    }
    fs::create_directories(o->out + "/runs");
    const std::string exe = self_exe();
    std::vector<Run> runs;
    for (size_t c = 0; c < labels.size(); ++c)
      for (int64_t s = 0; s < o->seeds; ++s) {
        Run r{labels[c], o->configs[c], s, "", ""};
        r.dir = fmt::format("{}/runs/{}-seed{}", o->out, labels[c], s);
        r.log = r.dir + ".log";
        runs.push_back(r);
      }
    const auto& stop = install_stop_handlers();
    // Job pool: each run moves train -> evaluate; --jobs children at a time.
    std::map<pid_t, size_t> active;
    std::vector<int> stage(runs.size(), 0);
    size_t next = 0, finished = 0;
    bool forwarded = false;
    for (const auto& r : runs) finished += r.done();
    fmt::print("compare: {} configs x {} seeds on {}; {} of {} runs already done; logs in {}/runs\n",
               labels.size(), o->seeds, o->env, finished, runs.size(), o->out);
    std::fflush(stdout);
    auto launch = [&](size_t k) {
      const auto args = next_step(runs[k], exe, o->env, o->train_episodes, o->eval_episodes);
      const bool evaluating = args[1] == "evaluate";
      const std::string target = evaluating ? runs[k].dir + "/eval.json.part" : runs[k].log;
      if (evaluating) std::remove(target.c_str());
      active[spawn(args, target)] = k;
      stage[k] = evaluating ? 2 : 1;
    };
    while (true) {
      while (!stop.load() && active.size() < static_cast<size_t>(o->jobs) && next < runs.size()) {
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
      const pid_t pid = ::waitpid(-1, &status, 0);
      if (pid < 0) {
        if (errno == EINTR) continue;
        throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
      }
      const auto it = active.find(pid);
      if (it == active.end()) continue;
      const size_t k = it->second;
      active.erase(it);
      const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
      if (stop.load()) continue;
      if (!ok) {
        for (const auto& [p, _] : active) ::kill(p, SIGTERM);
        throw std::runtime_error(
            fmt::format("run {} (seed {}) failed; see {}", runs[k].label, runs[k].seed, runs[k].log));
      }
      if (stage[k] == 2) {
        fs::rename(runs[k].dir + "/eval.json.part", runs[k].dir + "/eval.json");
        fmt::print("done: {} seed {} ({}/{})\n", runs[k].label, runs[k].seed, ++finished, runs.size());
        std::fflush(stdout);
      } else {
        launch(k);  // trained: evaluate next
      }
    }
    if (stop.load()) {
      fmt::print(stderr,
                 "exac: compare interrupted; finished runs are kept, rerun the same command to resume\n");
      return 128 + (stop_signal() ? stop_signal() : SIGINT);
    }

    // ---- statistics ---------------------------------------------------------------------
    struct PerConfig {
      std::vector<std::vector<double>> rewards, curves;  // per seed
      std::vector<double> pooled, train_time, convergence, switch_freq;
    };
    std::map<std::string, PerConfig> data;
    for (const auto& r : runs) {
      auto& d = data[r.label];
      d.rewards.push_back(read_rewards(r.dir + "/eval.json"));
      d.pooled.insert(d.pooled.end(), d.rewards.back().begin(), d.rewards.back().end());
      const auto s = nlohmann::json::parse(io::read_file(r.dir + "/summary.json"));
      d.train_time.push_back(s.at("wall_s").get<double>());
      if (s.contains("switches_per_100_episodes")) d.switch_freq.push_back(s["switches_per_100_episodes"]);
      // Training stops at the first update after --train-episodes episodes;
      // curves and convergence use exactly the first --train-episodes.
      auto curve = column(r.dir + "/metrics.csv", "reward");
      if (static_cast<int64_t>(curve.size()) > o->train_episodes) curve.resize(o->train_episodes);
      d.convergence.push_back(static_cast<double>(convergence_episode(curve)));
      d.curves.push_back(curve);
    }
    nlohmann::json results = {{"env", o->env},
                              {"seeds", o->seeds},
                              {"train_episodes", o->train_episodes},
                              {"eval_episodes", o->eval_episodes},
                              {"eval_seed", kEvalSeed},
                              {"convergence_definition",
                               "first episode after which the 20-episode moving average of training reward "
                               "stays within 5% of its final value"},
                              {"configs", nlohmann::json::object()},
                              {"comparisons", nlohmann::json::array()}};
    for (const auto& label : labels) {
      const auto& d = data[label];
      const auto s = stats::summarize(d.pooled);
      nlohmann::json per_seed = nlohmann::json::array();
      for (size_t k = 0; k < d.rewards.size(); ++k)
        per_seed.push_back({{"seed", k},
                            {"mean", json_number(mean_of(d.rewards[k]))},
                            {"rewards", d.rewards[k]},
                            {"training_time_s", d.train_time[k]},
                            {"convergence_episode", d.convergence[k]},
                            {"training_rewards", d.curves[k]}});
      nlohmann::json summary = summary_json(s);
      summary["convergence_episode"] = mean_of(d.convergence);
      summary["training_time_s"] = mean_of(d.train_time);
      summary["switches_per_100_episodes"] =
          d.switch_freq.empty() ? nlohmann::json(nullptr) : json_number(mean_of(d.switch_freq));
      summary["per_seed"] = per_seed;
      results["configs"][label] = summary;
    }
    envs::Rng rng(12345);
    const auto& a = data[labels[0]];
    std::string md = fmt::format(
        "# {} against {} on {}\n\n{} seeds x {} evaluation episodes each (greedy, seeds {}..{}), after {} "
        "training episodes.\n\n",
        labels[0], fmt::join(std::vector<std::string>(labels.begin() + 1, labels.end()), ", "), o->env,
        o->seeds, o->eval_episodes, kEvalSeed, kEvalSeed + o->eval_episodes - 1, o->train_episodes);
    std::string csv = "metric";
    for (const auto& l : labels) csv += "," + l;
    csv += "\n";
    auto row_all = [&](const std::string& name, auto get, int digits = 4) {
      md += "| " + name;
      csv += name;
      for (const auto& l : labels) {
        const double v = get(results["configs"][l]);
        md += " | " + cell(v, digits);
        csv += "," + (std::isfinite(v) ? fmt::format("{}", v) : std::string());
      }
      md += " |\n";
      csv += "\n";
    };
    md += "| metric";
    for (const auto& l : labels) md += " | " + l;
    md += " |\n| ---";
    for (size_t k = 0; k < labels.size(); ++k) md += " | ---";
    md += " |\n";
    auto field = [](const char* key) {
      return [key](const nlohmann::json& j) { return j[key].is_null() ? NAN : j[key].get<double>(); };
    };
    row_all("max reward", field("max"));
    row_all("mean reward", field("mean"));
    row_all("std", field("std"));
    row_all("skewness", field("skewness"));
    row_all("kurtosis", field("kurtosis"));
    row_all("convergence episode (mean over seeds)", field("convergence_episode"));
    row_all("training time (s, mean over seeds)", field("training_time_s"));
    row_all("mode switches per 100 episodes", field("switches_per_100_episodes"));
    md += "\n";
    for (size_t c = 1; c < labels.size(); ++c) {
      const auto& b = data[labels[c]];
      const auto pooled = stats::compare(a.pooled, b.pooled);
      // Per seed (seed k of A against seed k of B) and a bootstrap over seeds.
      std::vector<double> diffs;
      std::vector<stats::Comparison> seeds;
      nlohmann::json per_seed = nlohmann::json::array();
      for (size_t k = 0; k < a.rewards.size(); ++k) {
        seeds.push_back(stats::compare(a.rewards[k], b.rewards[k]));
        diffs.push_back(seeds.back().mean_difference);
        nlohmann::json row = comparison_json(seeds.back());
        row["seed"] = k;
        per_seed.push_back(row);
      }
      std::vector<double> boot(o->bootstrap);
      for (auto& v : boot) {
        double sum = 0;
        for (size_t k = 0; k < diffs.size(); ++k)
          sum += diffs[static_cast<size_t>(rng.uniform() * static_cast<double>(diffs.size()))];
        v = sum / static_cast<double>(diffs.size());
      }
      std::sort(boot.begin(), boot.end());
      const double lo = boot[static_cast<size_t>(0.025 * (boot.size() - 1))];
      const double hi = boot[static_cast<size_t>(0.975 * (boot.size() - 1))];
      nlohmann::json pair = comparison_json(pooled);
      pair["a"] = labels[0];
      pair["b"] = labels[c];
      pair["mean_difference_ci95_over_seeds"] = {json_number(lo), json_number(hi)};
      pair["per_seed"] = per_seed;
      results["comparisons"].push_back(pair);
      md += fmt::format("## {} against {} (pooled over seeds)\n\n| statistic | value |\n| --- | --- |\n",
                        labels[0], labels[c]);
      md += fmt::format("| mean difference | {} |\n", cell(pooled.mean_difference));
      md += fmt::format("| 95% bootstrap CI of the mean difference across seeds | [{}, {}] |\n", cell(lo),
                        cell(hi));
      md += fmt::format("| relative improvement (%) | {} |\n", cell(pooled.relative_improvement_pct));
      md += fmt::format("| variance ratio | {} |\n", cell(pooled.variance_ratio));
      md += fmt::format("| Welch's t | {} (p = {}) |\n", cell(pooled.welch_t.statistic),
                        cell(pooled.welch_t.p_value));
      md += fmt::format("| Mann-Whitney U | {} (p = {}) |\n\n", cell(pooled.mann_whitney.statistic, 8),
                        cell(pooled.mann_whitney.p_value));
      md += "| seed | mean difference | Welch's p | Mann-Whitney p |\n| --- | --- | --- | --- |\n";
      for (size_t k = 0; k < seeds.size(); ++k)
        md += fmt::format("| {} | {} | {} | {} |\n", k, cell(seeds[k].mean_difference),
                          cell(seeds[k].welch_t.p_value), cell(seeds[k].mann_whitney.p_value));
      md += "\n";
      csv += fmt::format("{}_vs_{}_mean_difference,{}\n", labels[0], labels[c], pooled.mean_difference);
      csv += fmt::format("{}_vs_{}_relative_improvement_pct,{}\n", labels[0], labels[c],
                         pooled.relative_improvement_pct);
      csv += fmt::format("{}_vs_{}_variance_ratio,{}\n", labels[0], labels[c], pooled.variance_ratio);
      csv += fmt::format("{}_vs_{}_welch_t,{}\n", labels[0], labels[c], pooled.welch_t.statistic);
      csv += fmt::format("{}_vs_{}_welch_p,{}\n", labels[0], labels[c], pooled.welch_t.p_value);
      csv += fmt::format("{}_vs_{}_mann_whitney_u,{}\n", labels[0], labels[c], pooled.mann_whitney.statistic);
      csv += fmt::format("{}_vs_{}_mann_whitney_p,{}\n", labels[0], labels[c], pooled.mann_whitney.p_value);
      csv += fmt::format("{}_vs_{}_mean_difference_ci95_lo,{}\n", labels[0], labels[c], lo);
      csv += fmt::format("{}_vs_{}_mean_difference_ci95_hi,{}\n", labels[0], labels[c], hi);
    }
    md +=
        "Statistics follow scipy.stats defaults (see the README): population std, biased skewness and excess "
        "kurtosis, Welch's two-sided t-test, Mann-Whitney U of the first config, two-sided, normal "
        "approximation with tie and continuity correction. Convergence episode: the first episode after "
        "which "
        "the 20-episode moving average of training reward stays within 5% of its final value. The confidence "
        "interval resamples seeds (with replacement) and averages their per-seed mean differences.\n";
    io::write_file_atomic(o->out + "/table.md", md);
    io::write_file_atomic(o->out + "/table.csv", csv);
    io::write_file_atomic(o->out + "/results.json", results.dump(1) + "\n");

    // ---- figures: data files and gnuplot scripts next to the PNGs ---------------------------
    std::string curves_plot =
        "set terminal pngcairo size 900,540\nset output 'learning_curves.png'\n"
        "set xlabel 'training episode'\nset ylabel 'reward (20-episode moving average)'\n"
        "set key top left\nset title 'Learning curves: mean and min-max band over seeds'\nplot ";
    std::string dist_plot =
        "set terminal pngcairo size 900,540\nset output 'reward_distribution.png'\n"
        "set xlabel 'evaluation reward'\nset ylabel 'episodes'\nset style fill transparent solid 0.4\n"
        "set title 'Evaluation rewards, pooled over seeds'\nplot ";
    for (size_t c = 0; c < labels.size(); ++c) {
      const auto& d = data[labels[c]];
      size_t len = d.curves[0].size();
      for (const auto& cv : d.curves) len = std::min(len, cv.size());
      std::string dat = "# episode mean min max (20-episode moving average over seeds)\n";
      std::vector<std::vector<double>> ma;
      for (const auto& cv : d.curves) ma.push_back(moving_average(cv, 20));
      for (size_t e = 0; e < len; ++e) {
        double sum = 0, lo = INFINITY, hi = -INFINITY;
        for (const auto& m : ma) {
          sum += m[e];
          lo = std::min(lo, m[e]);
          hi = std::max(hi, m[e]);
        }
        dat += fmt::format("{} {} {} {}\n", e + 1, sum / ma.size(), lo, hi);
      }
      io::write_file_atomic(o->out + "/curve_" + labels[c] + ".dat", dat);
      std::map<int, int> bins;
      for (double v : d.pooled) ++bins[static_cast<int>(std::floor(v / 10.0))];
      std::string hist = "# bin_center count (bins of 10)\n";
      for (const auto& [bin, count] : bins) hist += fmt::format("{} {}\n", bin * 10 + 5, count);
      io::write_file_atomic(o->out + "/rewards_" + labels[c] + ".dat", hist);
      curves_plot += fmt::format(
          "{}'curve_{}.dat' using 1:3:4 with filledcurves lc {} fs transparent solid 0.2 notitle, "
          "'' using 1:2 with lines lw 2 lc {} title '{}'",
          c ? ", " : "", labels[c], c + 1, c + 1, labels[c]);
      dist_plot += fmt::format("{}'rewards_{}.dat' using 1:2:(10) with boxes lc {} title '{}'", c ? ", " : "",
                               labels[c], c + 1, labels[c]);
    }
    io::write_file_atomic(o->out + "/learning_curves.gp", curves_plot + "\n");
    io::write_file_atomic(o->out + "/reward_distribution.gp", dist_plot + "\n");
    const auto failed = io::render_figures(o->out, {"learning_curves.gp", "reward_distribution.gp"});
    if (!failed.empty()) fmt::print(stderr, "exac: {}\n", io::render_hint(o->out, failed));
    fmt::print("{}", md);
    fmt::print(
        "\nwritten: {0}/table.md, {0}/table.csv, {0}/results.json, {0}/learning_curves.png, "
        "{0}/reward_distribution.png\n",
        o->out);
    return 0;
  };
  return {cmd, run};
}

}  // namespace exac::tools
