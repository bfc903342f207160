#pragma once
// The named environments and their options: one table that `exac envs`,
// the config loader, the CLI flags, checkpoints and exports all read, so an
// environment and each of its options exist in one place only. The only
// file outside an environment's own that names a concrete class.
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "envs/env.hpp"

namespace exac::envs {

// The paper's task: what train and compare use when no environment is named.
inline constexpr const char* kDefaultEnv = "ChallengingCartPole-v1";

// A function rather than a pointer: an external entry's factory holds what
// it makes its environments from (the Python bridge: the user's factory).
using EnvFactory = std::function<std::unique_ptr<Env>(const EnvSettings& settings, uint64_t seed)>;

struct EnvSpec {
  std::string name;
  std::string summary;
  // The dynamics (the class): presets of one family (CartPole-v1 and
  // ChallengingCartPole-v1) share observations and actions, so a model
  // trained on one may be evaluated on the other; across families never.
  std::string family;
  double reward_threshold = 0.0;  // Gymnasium's: the mean over 100 episodes that counts as solved (NaN: none)
  std::vector<OptionSpec> options;  // every option with this entry's default, the common ones first
  bool normalize = false;           // default of the `normalize` option
  EnvFactory make;
  bool external = false;  // defined outside exac at run time (register_external_env)
};

// The built-in environments (exac envs lists them).
const std::vector<EnvSpec>& env_specs();
// Throws std::invalid_argument listing the known names. Looks among the
// built-in entries, then among the external ones.
const EnvSpec& find_env(const std::string& name);

// An environment defined at run time outside exac (the Python module's
// bridge to a user's Gymnasium environment, docs/python.md "Your own
// environment"): its family is its name, its options the ones every entry
// has (normalize, previous_action). Registering a name again replaces the
// entry; not while a run uses it (the entry is read without a lock).
// Throws std::invalid_argument for the name of a built-in entry.
void register_external_env(const std::string& name, const std::string& summary, EnvFactory make);
// Whether `name` is registered as an external entry now.
bool has_external_env(const std::string& name);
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
ActionSpace action_space(const EnvSettings& env);
std::vector<std::string> action_names(const EnvSettings& env);
// The value of one option as text (parseable by resolve_env); throws
// std::invalid_argument for a key this environment does not have.
std::string option_value(const EnvSettings& env, const std::string& key);

}  // namespace exac::envs
