// exac envs: list environments and their options.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "envs/registry.hpp"
#include "tools/commands.hpp"

namespace exac::tools {

Command add_envs(CLI::App& app) {
  auto* cmd = app.add_subcommand("envs", "List environments and their options with defaults");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // the last one wins
  auto json = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json, "print JSON");
  auto run = [json]() -> int {
    nlohmann::json all = nlohmann::json::array();
    for (const auto& spec : envs::env_specs()) {
      const envs::EnvSettings s = envs::resolve_env(spec.name, {});
      nlohmann::json options = nlohmann::json::object();
      if (!*json)
        fmt::print("{}\n  {}\n  observation: {} floats, actions: 2\n", spec.name, spec.summary,
                   envs::observation_size(s));
      for (const auto& o : envs::option_specs()) {
        const std::string value = envs::option_value(s, o.key);
        options[o.key] = value;
        if (!*json) fmt::print("    --env.{:<20} {:<8} {}\n", o.key, value.empty() ? "\"\"" : value, o.help);
      }
      all.push_back({{"name", spec.name}, {"summary", spec.summary}, {"options", options}});
      if (!*json) fmt::print("\n");
    }
    if (*json) fmt::print("{}\n", all.dump(2));
    return 0;
  };
  return {cmd, run};
}

}  // namespace exac::tools
