// exac rollout: play given actions in an environment and print the trajectory.
#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <sstream>

#include "envs/registry.hpp"
#include "src/io/config.hpp"
#include "src/io/files.hpp"
#include "tools/commands.hpp"
#include "tools/rollout_input.hpp"

namespace exac::tools {
namespace {

// Discrete actions, or (continuous, num_actions values per step) the values, as doubles.
std::vector<double> parse_actions(const std::string& spec, int num_actions, bool continuous) {
  std::error_code ec;  // a long action list is no valid path: not an error
  const bool is_file = std::filesystem::is_regular_file(spec, ec);
  // A word with a slash is a path, never a list of actions: name the file.
  if (!is_file && spec.find('/') != std::string::npos)
    throw io::UsageError("--actions: cannot read file '" + spec + "': " +
                         (std::filesystem::exists(spec, ec) ? "not a regular file" : "no such file"));
  const std::string text = is_file ? io::read_file(spec) : spec;
  try {
    const std::string origin = is_file ? " (in file " + spec + ")" : std::string();
    if (continuous) return parse_action_values(text, num_actions, origin);
    const std::vector<int> actions = parse_action_list(text, num_actions, origin);
    return {actions.begin(), actions.end()};
  } catch (const io::UsageError& e) {
    if (is_file || split_list(spec).size() != 1) throw;
    throw io::UsageError(std::string(e.what()) + "; no file of that name exists either");  // a mistyped file name
  }
}

}  // namespace

Command add_rollout(CLI::App& app) {
  auto* cmd = app.add_subcommand("rollout", "Play a fixed action sequence and print the trajectory as CSV");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // the last one wins
  struct Opts {
    std::string env = envs::env_specs().front().name;  // the plain first entry
    uint64_t seed = 0;
    std::string init, actions, format = "csv";
    std::map<std::string, std::string> env_options;
  };
  auto o = std::make_shared<Opts>();
  cmd->add_option("--env", o->env, "environment (see exac envs)")->capture_default_str();
  auto* seed = cmd->add_option("--seed", o->seed,
                               "seed of the env's generator (initial state, noise, perturbation frequency)")
                   ->capture_default_str();
  auto* init = cmd->add_option("--init", o->init,
                               "initial physical state, comma-separated, in Gymnasium's `state` order (exac envs "
                               "lists it; CartPole: x,x_dot,theta,theta_dot), instead of a random reset");
  cmd->add_option("--actions", o->actions,
                  "actions as a comma-separated list, or a file of them: integers from 0, or for an env of "
                  "continuous actions their values (one per action dimension per step; see exac envs)")
      ->required();
  cmd->add_option("--format", o->format, "output format")
      ->check(CLI::IsMember({"csv"}))
      ->capture_default_str();
  add_env_option_flags(*cmd, o->env_options);
  cmd->footer(
      "Row 0 is the reset observation (reward 0); row k the observation after action k. Observations "
      "are as the environment emits them (before any normalisation), 9 significant digits. Stops at "
      "the end of the episode.");
  (void)seed;
  (void)init;

  auto run = [o, init]() -> int {
    envs::EnvSettings settings;
    try {
      settings = envs::resolve_env(o->env, o->env_options);
    } catch (const std::invalid_argument& e) {
      throw io::UsageError(e.what());
    }
    const auto env = envs::make_env(settings, o->seed);
    const bool continuous = env->continuous_actions();
    const int per_step = continuous ? env->num_actions() : 1;
    const std::vector<double> actions = parse_actions(o->actions, env->num_actions(), continuous);
    const size_t steps = actions.size() / per_step;
    const int f = env->observation_size();
    std::vector<float> obs(f);
    if (init->count() > 0) {
      const std::vector<double> state = parse_initial_state(o->init, env->state_names(), settings.name);
      env->reset_to(state, obs.data());
    } else {
      env->reset(o->seed, obs.data());
    }
    std::string out = "step";
    for (int k = 0; k < f; ++k) out += fmt::format(",obs_{}", k);
    out += ",reward,terminated,truncated\n";
    auto row = [&](size_t step, double reward, bool term, bool trunc) {
      out += std::to_string(step);
      for (float v : obs) out += fmt::format(",{:.9g}", v);
      out += fmt::format(",{},{},{}\n", reward, term ? 1 : 0, trunc ? 1 : 0);
    };
    row(0, 0.0, false, false);
    size_t played = 0;
    for (; played < steps; ++played) {
      const auto r = continuous ? env->step(actions.data() + played * per_step, obs.data())
                                : env->step(static_cast<int>(actions[played]), obs.data());
      row(played + 1, r.reward, r.terminated, r.truncated);
      if (r.terminated || r.truncated) {
        ++played;
        break;
      }
    }
    fmt::print("{}", out);
    if (played < steps)
      fmt::print(stderr, "exac: episode ended after {} steps; {} remaining actions not played\n", played,
                 steps - played);
    return 0;
  };
  return {cmd, run};
}

}  // namespace exac::tools
