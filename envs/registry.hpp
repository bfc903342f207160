#pragma once
// The named environments and their options: one table that `exac envs`,
// the config loader and the CLI flags all read, so an option exists in one
// place only.
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "envs/cartpole.hpp"

namespace exac::envs {

enum class OptionType { kDouble, kInt, kBool, kString };

struct EnvSettings;

struct OptionSpec {
  std::string key;  // as written in [env] of a config and as --env.KEY
  OptionType type;
  std::string help;  // one line, with units
  // Parses text into the option (throws std::invalid_argument naming it) / formats it.
  std::function<void(EnvSettings&, const std::string&)> set;
  std::function<std::string(const EnvSettings&)> get;
};

struct EnvSpec {
  std::string name;
  std::string summary;
  CartPoleOptions defaults;
  bool normalize = false;  // running observation normalisation between env and agent
};

const std::vector<OptionSpec>& option_specs();
const std::vector<EnvSpec>& env_specs();
// Throws std::invalid_argument listing the known names.
const EnvSpec& find_env(const std::string& name);

// A resolved environment: the preset's defaults with overrides applied.
struct EnvSettings {
  std::string name;
  CartPoleOptions options;
  bool normalize = false;
};

// overrides: option key -> value as text. Throws std::invalid_argument
// naming the unknown key or the bad value.
EnvSettings resolve_env(const std::string& name, const std::map<std::string, std::string>& overrides);
// Observations per step and their names, from the environment's options.
int observation_size(const EnvSettings& env);
std::vector<std::string> observation_names(const EnvSettings& env);
// The value of one option as text (parseable by resolve_env).
std::string option_value(const EnvSettings& env, const std::string& key);

}  // namespace exac::envs
