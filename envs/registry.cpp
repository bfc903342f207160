#include "envs/registry.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <utility>

#include "envs/acrobot.hpp"
#include "envs/card_games.hpp"
#include "envs/cartpole.hpp"
#include "envs/continuous_control.hpp"
#include "envs/mountain_car.hpp"
#include "envs/position_only_cartpole.hpp"
#include "envs/previous_action.hpp"

namespace exac::envs {
namespace {

// The options of the physics tasks (the classic-control ones and CartPole's
// presets); POPGym's tasks fix their own noise and length.
std::vector<OptionSpec> physics_options(int64_t max_episode_steps) {
  using T = OptionType;
  return {
      {"noise_std", T::kDouble, "sigma of Gaussian noise on every observation", "0"},
      {"mask_velocity", T::kBool, "observe no velocities (the partially observed variant)", "false"},
      {"max_episode_steps", T::kInt, "truncation limit in steps", std::to_string(max_episode_steps)},
  };
}

// What every environment has, after `own`.
std::vector<OptionSpec> common_options(std::vector<OptionSpec> own, bool normalize) {
  using T = OptionType;
  own.push_back({"normalize", T::kBool,
                 "normalise observations with a running mean/variance (agent side, saved in checkpoints)",
                 normalize ? "true" : "false"});
  own.push_back({"previous_action", T::kBool,
                 "append the previous action (one-hot, or a continuous action's values) and a first-step "
                 "flag to the observation (POPGym's)",
                 "false"});
  return own;
}

// One registry entry: the class E provides kFamily, options() and a
// constructor E(const EnvSettings&, uint64_t seed). `defaults` overrides
// option defaults (a preset of the same dynamics).
template <typename E>
EnvSpec entry(const char* name, const char* summary, double reward_threshold, std::vector<OptionSpec> common,
              std::map<std::string, std::string> defaults = {}) {
  EnvSpec s;
  s.name = name;
  s.summary = summary;
  s.family = E::kFamily;
  s.reward_threshold = reward_threshold;
  const auto n = defaults.find("normalize");
  s.normalize = n != defaults.end() && n->second == "true";
  s.options = common_options(std::move(common), s.normalize);
  for (auto& o : E::options()) s.options.push_back(o);
  for (auto& o : s.options)
    if (const auto it = defaults.find(o.key); it != defaults.end()) o.default_value = it->second;
  s.make = [](const EnvSettings& settings, uint64_t seed) -> std::unique_ptr<Env> {
    std::unique_ptr<Env> env = std::make_unique<E>(settings, seed);
    return settings.flag("previous_action") ? with_previous_action(std::move(env)) : std::move(env);
  };
  return s;
}

// POPGym's tasks: the best return is 1 (POPGym names no threshold).
template <typename E>
EnvSpec popgym(const char* name, const char* summary, std::map<std::string, std::string> defaults = {}) {
  return entry<E>(name, summary, 1.0, {}, std::move(defaults));
}

std::string fmt_double(double v) {
  // Shortest text that reads back as the same double.
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

// The value's canonical text for its type; throws naming the option.
std::string canonical(const OptionSpec& o, const std::string& text) {
  const std::string& key = o.key;
  errno = 0;
  char* end = nullptr;
  switch (o.type) {
    case OptionType::kDouble: {
      const double v = std::strtod(text.c_str(), &end);
      if (text.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
        throw std::invalid_argument("env." + key + ": expected a number, got '" + text + "'");
      return fmt_double(v);
    }
    case OptionType::kInt: {
      const long long v = std::strtoll(text.c_str(), &end, 10);
      if (text.empty() || *end != '\0' || errno == ERANGE)
        throw std::invalid_argument("env." + key + ": expected an integer, got '" + text + "'");
      return std::to_string(v);
    }
    case OptionType::kBool:
      if (text == "true" || text == "1") return "true";
      if (text == "false" || text == "0") return "false";
      throw std::invalid_argument("env." + key + ": expected true or false, got '" + text + "'");
    case OptionType::kString:
      return text;
  }
  return text;
}

const OptionSpec* find_option(const EnvSpec& spec, const std::string& key) {
  for (const auto& o : spec.options)
    if (o.key == key) return &o;
  return nullptr;
}

}  // namespace

const std::vector<EnvSpec>& env_specs() {
  static const std::vector<EnvSpec> specs = {
      entry<CartPole>("CartPole-v1", "Gymnasium's CartPole-v1, exactly", 475.0, physics_options(500)),
      entry<CartPole>("ChallengingCartPole-v1",
                      "CartPole-v1 with the eXActor-Critic paper's observation noise, periodic "
                      "perturbations, non-linear drag and state normalisation",
                      475.0, physics_options(500),
                      {{"noise_std", "0.01"},
                       {"perturb_pos_amp", "0.1"},
                       {"perturb_vel_amp", "0.05"},
                       {"drag_coef", "0.01"},
                       {"normalize", "true"}}),
      entry<Acrobot>("Acrobot-v1", "Gymnasium's Acrobot-v1 (book dynamics), exactly", -100.0,
                     physics_options(500)),
      entry<MountainCar>("MountainCar-v0", "Gymnasium's MountainCar-v0, exactly (sparse reward)", -110.0,
                         physics_options(200)),
      // Gymnasium registers Pendulum-v1 with no reward threshold.
      entry<Pendulum>("Pendulum-v1", "Gymnasium's Pendulum-v1, exactly (a continuous torque)",
                      std::numeric_limits<double>::quiet_NaN(), physics_options(200)),
      entry<MountainCarContinuous>("MountainCarContinuous-v0",
                                   "Gymnasium's MountainCarContinuous-v0, exactly (a continuous force)", 90.0,
                                   physics_options(999)),
      popgym<RepeatFirst>("RepeatFirst-v0",
                          "POPGym's RepeatFirst: name the suit of the first card, every step"),
      popgym<RepeatPrevious>("RepeatPrevious-v0",
                             "POPGym's RepeatPrevious: name the suit of the card shown k - 1 steps ago"),
      popgym<CountRecall>("CountRecall-v0",
                          "POPGym's CountRecall: say how many cards of the queried kind were dealt so far"),
      popgym<Autoencode>("Autoencode-v0",
                         "POPGym's Autoencode: watch a deck, then name its suits in reverse order"),
      popgym<PositionOnlyCartPole>("PositionOnlyCartPole-v0",
                                   "POPGym's PositionOnlyCartPole: CartPole seen as position and angle only"),
      popgym<PositionOnlyCartPole>(
          "NoisyPositionOnlyCartPole-v0",
          "POPGym's NoisyPositionOnlyCartPole: the same with clipped observation noise", {{"noisy", "true"}}),
  };
  return specs;
}

namespace {

// External entries: a deque, so that a reference find_env returned stays
// valid as entries are added.
struct ExternalEntries {
  std::mutex mutex;
  std::deque<EnvSpec> specs;
};
ExternalEntries& external_entries() {
  static ExternalEntries* entries = new ExternalEntries;  // never destroyed: a factory may hold
  return *entries;                                        // objects of an interpreter gone at exit
}

const EnvSpec* find_external(const std::string& name) {
  auto& e = external_entries();
  std::lock_guard<std::mutex> lock(e.mutex);
  for (const auto& s : e.specs)
    if (s.name == name) return &s;
  return nullptr;
}

}  // namespace

void register_external_env(const std::string& name, const std::string& summary, EnvFactory make) {
  for (const auto& s : env_specs())
    if (s.name == name) throw std::invalid_argument("'" + name + "' names a built-in environment");
  if (name.empty()) throw std::invalid_argument("an external environment needs a name");
  EnvSpec spec;
  spec.name = name;
  spec.summary = summary;
  spec.family = name;
  spec.options = common_options({}, false);
  spec.make = std::move(make);
  spec.external = true;
  auto& e = external_entries();
  std::lock_guard<std::mutex> lock(e.mutex);
  for (auto& s : e.specs)
    if (s.name == name) {
      s = std::move(spec);
      return;
    }
  e.specs.push_back(std::move(spec));
}

bool has_external_env(const std::string& name) { return find_external(name) != nullptr; }

const EnvSpec& find_env(const std::string& name) {
  std::string known;
  for (const auto& s : env_specs()) {
    if (s.name == name) return s;
    known += (known.empty() ? "" : ", ") + s.name;
  }
  if (const EnvSpec* s = find_external(name)) return *s;
  if (name.rfind("python:", 0) == 0)
    throw std::invalid_argument("environment '" + name +
                                "' is a Python environment: train, evaluate and explain it from Python with "
                                "its factory (docs/python.md, \"Your own environment\")");
  throw std::invalid_argument("unknown environment '" + name + "' (known: " + known + ")");
}

const std::vector<OptionSpec>& all_options() {
  static const std::vector<OptionSpec> all = [] {
    std::vector<OptionSpec> out;
    for (const auto& spec : env_specs())
      for (const auto& o : spec.options) {
        bool seen = false;
        for (const auto& known : out) seen = seen || known.key == o.key;
        if (!seen) out.push_back(o);
      }
    return out;
  }();
  return all;
}

const EnvSpec& spec_of(const EnvSettings& settings) { return find_env(settings.name); }

EnvSettings resolve_env(const std::string& name, const std::map<std::string, std::string>& overrides) {
  const EnvSpec& spec = find_env(name);
  EnvSettings env;
  env.name = spec.name;
  for (const auto& o : spec.options) env.options[o.key] = o.default_value;
  for (const auto& [key, text] : overrides) {
    const OptionSpec* option = find_option(spec, key);
    if (option == nullptr) {
      bool elsewhere = false;
      for (const auto& o : all_options()) elsewhere = elsewhere || o.key == key;
      throw std::invalid_argument("unknown environment option 'env." + key + "'" +
                                  (elsewhere ? " for " + spec.name + " (see exac envs)" : std::string()));
    }
    env.options[key] = canonical(*option, text);
  }
  env.normalize = env.options.at("normalize") == "true";
  try {
    (void)spec.make(env, 0);  // the environment validates its options
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("env.") + e.what());
  }
  return env;
}

std::unique_ptr<Env> make_env(const EnvSettings& settings, uint64_t seed) {
  return spec_of(settings).make(settings, seed);
}

int observation_size(const EnvSettings& env) { return make_env(env)->observation_size(); }
std::vector<std::string> observation_names(const EnvSettings& env) { return make_env(env)->observation_names(); }
int num_actions(const EnvSettings& env) { return make_env(env)->num_actions(); }
ActionSpace action_space(const EnvSettings& env) { return make_env(env)->action_space(); }
std::vector<std::string> action_names(const EnvSettings& env) { return make_env(env)->action_names(); }

std::string option_value(const EnvSettings& env, const std::string& key) {
  const auto it = env.options.find(key);
  if (it == env.options.end())
    throw std::invalid_argument("unknown environment option 'env." + key + "' for " + env.name);
  return it->second;
}


}  // namespace exac::envs
