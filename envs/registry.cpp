#include "envs/registry.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace exac::envs {
namespace {

EnvSpec challenging() {
  EnvSpec s;
  s.name = "ChallengingCartPole-v1";
  s.summary =
      "CartPole-v1 with the eXActor-Critic paper's observation noise, periodic perturbations, "
      "non-linear drag and state normalisation";
  s.defaults.noise_std = 0.01;
  s.defaults.perturb_pos_amp = 0.1;
  s.defaults.perturb_vel_amp = 0.05;
  s.defaults.drag_coef = 0.01;
  s.normalize = true;
  return s;
}

double parse_double(const std::string& key, const std::string& text) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
    throw std::invalid_argument("env." + key + ": expected a number, got '" + text + "'");
  return v;
}

int64_t parse_int(const std::string& key, const std::string& text) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno == ERANGE)
    throw std::invalid_argument("env." + key + ": expected an integer, got '" + text + "'");
  return v;
}

bool parse_bool(const std::string& key, const std::string& text) {
  if (text == "true" || text == "1") return true;
  if (text == "false" || text == "0") return false;
  throw std::invalid_argument("env." + key + ": expected true or false, got '" + text + "'");
}

std::string fmt_double(double v) {
  // Shortest text that reads back as the same double.
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

template <typename T>
OptionSpec member(const char* key, const char* help, T CartPoleOptions::*m) {
  OptionSpec spec;
  spec.key = key;
  spec.help = help;
  if constexpr (std::is_same_v<T, double>) {
    spec.type = OptionType::kDouble;
    spec.set = [m, k = std::string(key)](EnvSettings& e, const std::string& t) {
      e.options.*m = parse_double(k, t);
    };
    spec.get = [m](const EnvSettings& e) { return fmt_double(e.options.*m); };
  } else if constexpr (std::is_same_v<T, int64_t>) {
    spec.type = OptionType::kInt;
    spec.set = [m, k = std::string(key)](EnvSettings& e, const std::string& t) {
      e.options.*m = parse_int(k, t);
    };
    spec.get = [m](const EnvSettings& e) { return std::to_string(e.options.*m); };
  } else {
    static_assert(std::is_same_v<T, bool>);
    spec.type = OptionType::kBool;
    spec.set = [m, k = std::string(key)](EnvSettings& e, const std::string& t) {
      e.options.*m = parse_bool(k, t);
    };
    spec.get = [m](const EnvSettings& e) { return std::string(e.options.*m ? "true" : "false"); };
  }
  return spec;
}

}  // namespace

const std::vector<OptionSpec>& option_specs() {
  static const std::vector<OptionSpec> specs = [] {
    using O = CartPoleOptions;
    std::vector<OptionSpec> v = {
        member("noise_std", "sigma of Gaussian noise on every observation", &O::noise_std),
        member("perturb_pos_amp", "amplitude A (m) of P(t) = A sin(2 pi f t) on cart position",
               &O::perturb_pos_amp),
        member("perturb_vel_amp", "amplitude A (m/s) of P(t) on cart velocity", &O::perturb_vel_amp),
        member("perturb_freq_min", "lower bound (Hz) of f ~ U[min, max], per episode", &O::perturb_freq_min),
        member("perturb_freq_max", "upper bound (Hz) of f ~ U[min, max], per episode", &O::perturb_freq_max),
        member("drag_coef", "C_d of the drag force F_d = -C_d v |v| added to F", &O::drag_coef),
        member("mask_velocity", "observe only cart position and pole angle", &O::mask_velocity),
        member("max_episode_steps", "truncation limit in steps", &O::max_episode_steps),
    };
    v.push_back({"regimes", OptionType::kString,
                 "parameter schedule 'EPISODE:PARAM=VALUE;...' (PARAM: masspole, length, force_mag)",
                 [](EnvSettings& e, const std::string& t) { e.options.regimes = parse_regimes(t); },
                 [](const EnvSettings& e) { return format_regimes(e.options.regimes); }});
    v.push_back({"normalize", OptionType::kBool,
                 "normalise observations with a running mean/variance (agent side, saved in checkpoints)",
                 [](EnvSettings& e, const std::string& t) { e.normalize = parse_bool("normalize", t); },
                 [](const EnvSettings& e) { return std::string(e.normalize ? "true" : "false"); }});
    return v;
  }();
  return specs;
}

const std::vector<EnvSpec>& env_specs() {
  static const std::vector<EnvSpec> specs = {
      {"CartPole-v1", "Gymnasium's CartPole-v1, exactly", CartPoleOptions{}, false},
      challenging(),
  };
  return specs;
}

const EnvSpec& find_env(const std::string& name) {
  std::string known;
  for (const auto& s : env_specs()) {
    if (s.name == name) return s;
    known += (known.empty() ? "" : ", ") + s.name;
  }
  throw std::invalid_argument("unknown environment '" + name + "' (known: " + known + ")");
}

const OptionSpec* find_option(const std::string& key) {
  for (const auto& o : option_specs())
    if (o.key == key) return &o;
  return nullptr;
}

int observation_size(const EnvSettings& env) { return static_cast<int>(observation_names(env).size()); }

std::vector<std::string> observation_names(const EnvSettings& env) {
  return CartPole::observation_names(env.options);
}

EnvSettings resolve_env(const std::string& name, const std::map<std::string, std::string>& overrides) {
  const EnvSpec& spec = find_env(name);
  EnvSettings env{spec.name, spec.defaults, spec.normalize};
  for (const auto& [key, text] : overrides) {
    const OptionSpec* option = find_option(key);
    if (option == nullptr) throw std::invalid_argument("unknown environment option 'env." + key + "'");
    option->set(env, text);
  }
  try {
    env.options.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("env.") + e.what());
  }
  return env;
}

std::string option_value(const EnvSettings& env, const std::string& key) {
  const OptionSpec* option = find_option(key);
  if (option == nullptr) throw std::invalid_argument("unknown environment option 'env." + key + "'");
  return option->get(env);
}

}  // namespace exac::envs
