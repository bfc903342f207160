#pragma once
// The named environments and their options: one table that `exac envs`,
// the config loader, the CLI flags, checkpoints and exports all read, so an
// environment and each of its options exist in one place only. The only
// file outside an environment's own that names a concrete class.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "envs/env.hpp"

namespace exac::envs {

// The paper's task: what train and compare use when no environment is named.
inline constexpr const char* kDefaultEnv = "ChallengingCartPole-v1";

using EnvFactory = std::unique_ptr<Env> (*)(const EnvSettings& settings, uint64_t seed);

struct EnvSpec {
  std::string name;
  std::string summary;
  // The dynamics (the class): presets of one family (CartPole-v1 and
  // ChallengingCartPole-v1) share observations and actions, so a model
  // trained on one may be evaluated on the other; across families never.
  std::string family;
  double reward_threshold = 0.0;  // Gymnasium's: the mean over 100 episodes that counts as solved
  std::vector<OptionSpec> options;  // every option with this entry's default, the common ones first
  bool normalize = false;           // default of the `normalize` option
  EnvFactory make = nullptr;
};

const std::vector<EnvSpec>& env_specs();
// Throws std::invalid_argument listing the known names.
const EnvSpec& find_env(const std::string& name);
// Every option key of any environment, each once, with the first help text
// (the config loader and the --env.KEY flags accept these; resolve_env then
// checks that the chosen environment has it).
const std::vector<OptionSpec>& all_options();

// overrides: option key -> value as text. Throws std::invalid_argument
// naming the unknown key or the bad value.
EnvSettings resolve_env(const std::string& name, const std::map<std::string, std::string>& overrides);
// A new environment for resolved settings, seeded (reset(seed) reseeds it).
std::unique_ptr<Env> make_env(const EnvSettings& settings, uint64_t seed = 0);
const EnvSpec& spec_of(const EnvSettings& settings);

// Shape and names, from the environment's options.
int observation_size(const EnvSettings& env);
std::vector<std::string> observation_names(const EnvSettings& env);
int num_actions(const EnvSettings& env);
std::vector<std::string> action_names(const EnvSettings& env);
// The value of one option as text (parseable by resolve_env); throws
// std::invalid_argument for a key this environment does not have.
std::string option_value(const EnvSettings& env, const std::string& key);

}  // namespace exac::envs
