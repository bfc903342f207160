// exac envs: list environments, their variables, actions and options.
#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "envs/registry.hpp"
#include "tools/commands.hpp"

namespace exac::tools {
namespace {

// Long lists (a card game's deck) as their first names, "..." and the last.
std::string joined(const std::vector<std::string>& items) {
  constexpr size_t kShown = 12;
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) {
    if (items.size() > kShown && i == kShown - 2) {
      out += ", ..., " + items.back();
      break;
    }
    out += (i ? ", " : "") + items[i];
  }
  return out;
}

}  // namespace

Command add_envs(CLI::App& app) {
  auto* cmd = app.add_subcommand("envs", "List environments: observations, actions, limits and options");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // the last one wins
  auto json = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json, "print JSON");
  auto run = [json]() -> int {
    nlohmann::json all = nlohmann::json::array();
    for (const auto& spec : envs::env_specs()) {
      const envs::EnvSettings s = envs::resolve_env(spec.name, {});
      const auto env = envs::make_env(s);
      const auto observations = env->observation_names();
      const auto actions = env->action_names();
      const envs::ActionSpace space = env->action_space();
      const auto state = env->state_names();
      const int64_t limit = env->time_limit();
      if (!*json) {
        fmt::print("{}  ({} dynamics)\n  {}\n", spec.name, spec.family, spec.summary);
        fmt::print("  observation ({}): {}\n", observations.size(), joined(observations));
        if (space.continuous) {
          std::string bounds;
          for (int i = 0; i < space.n; ++i)
            bounds += fmt::format("{}{} in [{}, {}]", i ? ", " : "", actions[i], space.low[i], space.high[i]);
          fmt::print("  actions: continuous, {} value{}: {}\n", space.n, space.n == 1 ? "" : "s", bounds);
        } else {
          fmt::print("  actions ({}): {}\n", actions.size(), joined(actions));
        }
        fmt::print("  state (rollout --init): {}\n", joined(state));
        fmt::print("  reward threshold: {}, episodes end by {} steps\n",
                   std::isnan(spec.reward_threshold) ? std::string("none (Gymnasium names none)")
                                                     : fmt::format("{}", spec.reward_threshold),
                   limit);
      }
      nlohmann::json options = nlohmann::json::object();
      for (const auto& o : spec.options) {
        const std::string value = envs::option_value(s, o.key);
        options[o.key] = value;
        if (!*json) fmt::print("    --env.{:<20} {:<8} {}\n", o.key, value.empty() ? "\"\"" : value, o.help);
      }
      all.push_back(
          {{"name", spec.name},
           {"family", spec.family},
           {"summary", spec.summary},
           {"observation_names", observations},
           {"action_names", actions},
           {"action_space", space.continuous
                                ? nlohmann::json{{"type", "box"}, {"low", space.low}, {"high", space.high}}
                                : nlohmann::json{{"type", "discrete"}, {"n", space.n}}},
           {"state_names", state},
           {"reward_threshold", std::isnan(spec.reward_threshold) ? nlohmann::json(nullptr)
                                                                  : nlohmann::json(spec.reward_threshold)},
           {"max_episode_steps", limit},
           {"options", options}});
      if (!*json) fmt::print("\n");
    }
    if (*json) fmt::print("{}\n", all.dump(2));
    return 0;
  };
  return {cmd, run};
}

}  // namespace exac::tools
