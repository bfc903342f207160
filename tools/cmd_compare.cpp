// exac compare: train several configs over several seeds, evaluate every
// run on the same seeds, and lay out the paper's Table 5 (first config
// against each other). Runs are child processes (tools/compare_jobs.cpp);
// the statistics and files come from tools/compare_report.cpp. An
// interrupted comparison resumes where it stopped.
#include <fmt/format.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <set>

#include "src/io/config.hpp"
#include "src/io/run_files.hpp"
#include "src/rl/seeds.hpp"
#include "tools/commands.hpp"
#include "tools/compare_jobs.hpp"
#include "tools/compare_report.hpp"
#include "tools/compare_slurm.hpp"

namespace exac::tools {
namespace fs = std::filesystem;
namespace {

constexpr uint64_t kEvalSeed = rl::kEvaluateSeed;  // every config is evaluated on the same episodes
// Study seed k trains with train.seed = spacing k: env i of that run is
// seeded spacing k + i, so that with a spacing of at least num_envs no two
// runs share an environment seed (with consecutive seeds, env 1 of seed 0
// would be env 0 of seed 1, and runs would replay each other's episodes).
constexpr int64_t kStudySeedSpacing = io::kMaxNumEnvs;

struct Opts {
  std::vector<std::string> configs;
  std::string env, out;  // env: --env, else the configs' own (they must agree)
  int64_t seeds = 10, first_seed = 0, seed_spacing = kStudySeedSpacing, train_episodes = 300,
          eval_episodes = 1000, jobs = 2, bootstrap = 10000;
  int64_t train_steps = 0, shift_window = 20;
  std::vector<std::string> sets;  // KEY=VALUE
  bool tensorboard = false;       // --tensorboard: train.tensorboard = true in every run
  // local: child processes here; slurm: an array job (tools/compare_slurm.hpp)
  std::string launcher = "local";
  SlurmLaunch slurm;
};

// --set KEY=VALUE, split; throws io::UsageError for one without '='.
std::vector<std::pair<std::string, std::string>> overrides(const Opts& o) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& s : o.sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0)
      throw io::UsageError("--set expects KEY=VALUE (such as env.mask_velocity=true), got '" + s + "'");
    out.emplace_back(s.substr(0, eq), s.substr(eq + 1));
  }
  if (o.tensorboard) out.emplace_back("train.tensorboard", "true");
  return out;
}

// Checks the options and every config (so that a bad one fails now, not in
// a child); returns the configs' labels (file stems). Sets o.env to the
// environment every run trains on: --env, else the one the configs (after
// --set) agree on.
std::vector<std::string> validate(Opts& o) {
  if (o.seeds <= 0) throw io::UsageError("--seeds must be > 0, got " + std::to_string(o.seeds));
  if (o.first_seed < 0)
    throw io::UsageError("--first-seed must be >= 0, got " + std::to_string(o.first_seed));
  if (o.seed_spacing < 1 || o.seed_spacing > io::kMaxTrainingSeed)
    throw io::UsageError(
        fmt::format("--seed-spacing must be in [1, {}], got {}", io::kMaxTrainingSeed, o.seed_spacing));
  if (o.first_seed > io::kMaxTrainingSeed || o.seeds > io::kMaxTrainingSeed ||
      o.first_seed + o.seeds - 1 > io::kMaxTrainingSeed / o.seed_spacing)
    throw io::UsageError(
        fmt::format("--first-seed {} with --seeds {} and --seed-spacing {} gives training seeds "
                    "past train.seed's maximum {}",
                    o.first_seed, o.seeds, o.seed_spacing, io::kMaxTrainingSeed));
  if (o.train_episodes <= 0)
    throw io::UsageError("--train-episodes must be > 0, got " + std::to_string(o.train_episodes));
  if (o.shift_window < 1)
    throw io::UsageError("--shift-window must be >= 1, got " + std::to_string(o.shift_window));
  if (o.eval_episodes <= 1)
    throw io::UsageError("--eval-episodes must be > 1, got " + std::to_string(o.eval_episodes));
  if (o.jobs <= 0) throw io::UsageError("--jobs must be > 0, got " + std::to_string(o.jobs));
  if (o.bootstrap <= 0) throw io::UsageError("--bootstrap must be > 0, got " + std::to_string(o.bootstrap));
  if (o.launcher != "local" && o.launcher != "slurm")
    throw io::UsageError("--launcher must be local or slurm, got '" + o.launcher + "'");
  if (!(o.slurm.poll_s >= 0.1 && o.slurm.poll_s <= 3600))
    throw io::UsageError(fmt::format("--slurm-poll must be in [0.1, 3600] seconds, got {}", o.slurm.poll_s));
  if (o.slurm.retries < 0)
    throw io::UsageError("--slurm-retries must be >= 0, got " + std::to_string(o.slurm.retries));
  (void)split_words(o.slurm.args, "--slurm-args");  // an unterminated quote fails before any work
  // --out is new, empty, or an earlier comparison (which resumes): never a folder of other files.
  std::error_code ec;
  if (fs::exists(o.out, ec) && !fs::is_directory(o.out, ec))
    throw io::UsageError("--out '" + o.out + "' exists and is not a directory; choose a new or empty directory");
  if (fs::exists(o.out, ec) && !fs::is_empty(o.out, ec) && !fs::exists(o.out + "/runs", ec))
    throw io::UsageError("--out '" + o.out +
                         "' is not empty and holds no earlier exac compare; choose a new or empty directory");
  std::vector<std::string> labels;
  std::vector<std::pair<std::string, std::string>> envs_of;  // config, its environment
  for (const auto& c : o.configs) {
    io::Config parsed = io::load_config_file(c);
    if (!o.env.empty()) io::set_field(parsed, "env.name", o.env);
    for (const auto& [key, value] : overrides(o)) io::set_field(parsed, key, value);
    parsed.validate();
    envs_of.emplace_back(c, parsed.env.name);
    if (o.seeds > 1 && o.seed_spacing < parsed.train.num_envs)
      fmt::print(
          stderr,
          "exac: warning: --seed-spacing {} is below train.num_envs = {} of {}: runs share environment "
          "seeds (env i of training seed s is seeded s + i)\n",
          o.seed_spacing, parsed.train.num_envs, c);
    const std::string label = fs::path(c).stem().string();
    if (std::find(labels.begin(), labels.end(), label) != labels.end())
      throw io::UsageError("two configs are named '" + label + "'; rename one");
    labels.push_back(label);
  }
  for (const auto& [config, env] : envs_of)
    if (env != envs_of.front().second)
      throw io::UsageError("the configs train on different environments (" + envs_of.front().first + ": " +
                           envs_of.front().second + ", " + config + ": " + env +
                           "); say which with --env or --set env.name=NAME");
  o.env = envs_of.front().second;
  return labels;
}

// Finished runs in OUT/runs that this comparison does not use (another seed layout, such as the
// consecutive seeds of comparisons made before --seed-spacing): their training seeds, sorted.
std::vector<int64_t> unused_finished_seeds(const std::string& out, const std::vector<CompareRun>& runs) {
  std::set<std::string> planned;
  std::set<std::string> labels;
  for (const auto& r : runs) {
    planned.insert(fs::path(r.dir).filename().string());
    labels.insert(r.label);
  }
  std::set<int64_t> seeds;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(out + "/runs", ec)) {
    const std::string name = entry.path().filename().string();
    const auto at = name.rfind("-seed");
    if (!entry.is_directory(ec) || at == std::string::npos || planned.count(name) ||
        !labels.count(name.substr(0, at)))
      continue;
    const std::string digits = name.substr(at + 5);
    if (digits.empty() || digits.size() > 10 || digits.find_first_not_of("0123456789") != std::string::npos)
      continue;
    if (fs::exists(entry.path() / io::run_files::kCompareEval, ec)) seeds.insert(std::stoll(digits));
  }
  return {seeds.begin(), seeds.end()};
}

// exac compare's work once its flags are parsed: every run (resuming), then the tables and figures.
int run_comparison(Opts& o, bool steps_given, bool jobs_given) {
  if (steps_given && o.train_steps <= 0)  // 0 is the default's "no step budget", never a budget
    throw io::UsageError("--train-steps must be > 0, got " + std::to_string(o.train_steps));
  auto labels = validate(o);  // first: it settles o.env
  if (jobs_given && o.launcher == "slurm")
    fmt::print(stderr,
               "exac: warning: --jobs has no effect with --launcher slurm: the scheduler runs the tasks\n");
  std::vector<int64_t> training_seeds;
  for (int64_t k = o.first_seed; k < o.first_seed + o.seeds; ++k)
    training_seeds.push_back(k * o.seed_spacing);
  const CompareSettings s{
      o.env,     std::move(labels), o.seeds,        o.train_episodes,          o.eval_episodes, o.bootstrap,
      kEvalSeed, o.train_steps,     o.shift_window, std::move(training_seeds), o.seed_spacing};
  fs::create_directories(o.out + "/runs");
  std::vector<CompareRun> runs;
  for (size_t c = 0; c < s.labels.size(); ++c)
    for (const int64_t seed : s.training_seeds) {
      const std::string dir = fmt::format("{}/runs/{}-seed{}", o.out, s.labels[c], seed);
      runs.push_back({s.labels[c], o.configs[c], seed, dir, dir + ".log"});
    }
  const auto finished =
      std::count_if(runs.begin(), runs.end(), [](const CompareRun& r) { return r.done(); });
  if (const auto unused = unused_finished_seeds(o.out, runs); !unused.empty())
    fmt::print(
        stderr,
        "exac: note: {}/runs holds finished runs of training seeds {} that this comparison does not use "
        "(study seed k trains with train.seed = {} k); one made before --seed-spacing used "
        "consecutive seeds, which --seed-spacing 1 resumes\n",
        o.out, fmt::join(unused, ", "), o.seed_spacing);
  fmt::print("compare: {} configs x {} seeds on {}, {} per run; {} of {} runs already done; logs in {}/runs\n",
             s.labels.size(), o.seeds, o.env,
             o.train_steps > 0 ? fmt::format("{} env steps", o.train_steps)
                                : fmt::format("{} episodes", o.train_episodes),
             finished, runs.size(), o.out);
  std::fflush(stdout);
  const auto& stop = install_stop_handlers();
  const CompareJobs jobs{self_exe(), o.env,         o.train_episodes, o.eval_episodes,
                         o.jobs,     o.train_steps, kEvalSeed,        overrides(o)};
  if (o.launcher == "slurm") {
    if (!run_slurm_jobs(o.out, runs, jobs, o.slurm, stop)) return stop.load() ? 128 + stop_signal() : 0;
  } else if (!run_compare_jobs(runs, jobs, stop)) {
    fmt::print(stderr,
               "exac: compare interrupted; finished runs are kept, rerun the same command to resume\n");
    return 128 + (stop_signal() ? stop_signal() : SIGINT);
  }
  const auto data = read_compare_results(runs, s);
  const Table5 t = table5(s, data);
  const std::string hint = write_compare_outputs(o.out, s, t, data);
  if (!hint.empty()) fmt::print(stderr, "exac: {}\n", hint);
  fmt::print("{}", t.md);
  fmt::print(
      "\nwritten: {0}/table.md, {0}/table.csv, {0}/results.json, {0}/learning_curves.png, "
      "{0}/reward_distribution.png, {0}/performance_profile.png\n",
      o.out);
  return 0;
}

}  // namespace

Command add_compare(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "compare", "Train configs over seeds, evaluate on common seeds, and tabulate the paper's Table 5");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  auto o = std::make_shared<Opts>();
  cmd->add_option(
         "--configs", o->configs,
         "one or more TOML configs; the first is compared against each other (one alone: its statistics "
         "across seeds, no comparison)")
      ->required()
      ->expected(1, 64)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->check(CLI::ExistingFile);
  cmd->add_option("--env", o->env,
                  "environment for every run (default: the configs' env.name, which must then agree)");
  cmd->add_option(
         "--seeds", o->seeds,
         "runs per config (a 95% interval across seeds needs at least 3; docs/studies/README.md asks "
         "10, or 20 where a run takes under a minute)")
      ->capture_default_str();
  cmd->add_option("--first-seed", o->first_seed,
                  "study seeds F .. F+S-1 (a confirmatory run takes seeds that no exploratory run used)")
      ->capture_default_str();
  cmd->add_option(
         "--seed-spacing", o->seed_spacing,
         "study seed k trains with train.seed = spacing * k; with spacing >= train.num_envs no two runs "
         "share an environment seed (1 gives the consecutive seeds of studies run before 2026-12-17)")
      ->capture_default_str();
  auto* episodes = cmd->add_option("--train-episodes", o->train_episodes, "training episodes per run (no early stop)")
                       ->capture_default_str();
  auto* steps = cmd->add_option("--train-steps", o->train_steps,
                  "an equal budget of env steps per run instead of episodes (models' episodes differ in length); "
                  "learning curves over env steps")
      ->excludes(episodes);
  cmd->add_option("--set", o->sets,
                  "KEY=VALUE for every run's config (repeatable), such as env.mask_velocity=true or "
                  "train.normalize_rewards=true")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  cmd->add_flag("--tensorboard", o->tensorboard,
                "TensorBoard scalars in every run directory: tensorboard --logdir OUT/runs shows one run per "
                "config and seed");
  cmd->add_option("--shift-window", o->shift_window,
                  "with a regime schedule (--env.regimes in the configs): episodes before and after each shift")
      ->capture_default_str();
  cmd->add_option("--eval-episodes", o->eval_episodes,
                  "greedy evaluation episodes per run, seeded " + std::to_string(kEvalSeed) + " + i")
      ->capture_default_str();
  auto* jobs =
      cmd->add_option("--jobs", o->jobs, "runs at a time (each one intra-op thread); --launcher local")
          ->capture_default_str();
  auto* launcher =
      cmd->add_option("--launcher", o->launcher,
                      "local (child processes on this machine) or slurm (one array job, a task per "
                      "config and seed; docs/cluster.md)")
          ->capture_default_str();
  cmd->add_option("--slurm-args", o->slurm.args,
                  "words passed to sbatch, such as \"--partition=cpu --time=02:00:00 --mem=4G\" (each task "
                  "asks for one CPU unless these say otherwise)")
      ->needs(launcher);
  cmd->add_option("--slurm-poll", o->slurm.poll_s, "seconds between squeue polls while waiting")
      ->capture_default_str()
      ->needs(launcher);
  cmd->add_option(
         "--slurm-retries", o->slurm.retries,
         "resubmissions of a cancelled, preempted or timed-out task before giving up, counted since its "
         "run last checkpointed")
      ->capture_default_str()
      ->needs(launcher);
  cmd->add_flag_function(
         "--no-wait", [o](int64_t) { o->slurm.wait = false; },
         "submit the tasks and return; the same command later waits for them and builds the tables")
      ->needs(launcher);
  cmd->add_option("--bootstrap", o->bootstrap, "bootstrap resamples for the confidence interval")
      ->capture_default_str();
  cmd->add_option("--out", o->out, "output directory (an interrupted comparison resumes in it)")->required();
  cmd->footer(
      "Writes table.md, table.csv, results.json, learning_curves.png, reward_distribution.png and "
      "performance_profile.png (with their "
      "data and gnuplot scripts) and runs/ (one run directory per config and seed). Each run evaluates its "
      "final model (latest.pt).");

  return {cmd, [o, steps, jobs]() { return run_comparison(*o, steps->count() > 0, jobs->count() > 0); }};
}

Command add_compare_task(CLI::App& app) {
  // Not for users: what one Slurm task of exac compare --launcher slurm runs (tools/compare_slurm.hpp).
  auto* cmd = app.add_subcommand("compare-task", "one task of exac compare --launcher slurm");
  cmd->group("");
  auto manifest = std::make_shared<std::string>();
  auto index = std::make_shared<int64_t>(-1);
  cmd->add_option("manifest", *manifest, "the comparison's slurm/tasks.json")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("index", *index, "the run (SLURM_ARRAY_TASK_ID)")->required();
  return {cmd, [manifest, index]() {
            const auto& stop = install_stop_handlers();
            if (run_slurm_task(*manifest, *index, stop)) return 0;
            fmt::print(stderr, "exac: task {} stopped; its run checkpointed and resumes when resubmitted\n",
                       *index);
            return 128 + (stop_signal() ? stop_signal() : SIGTERM);
          }};
}

}  // namespace exac::tools
