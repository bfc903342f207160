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

}  // namespace

const std::vector<OptionSpec>& option_specs() {
  static const std::vector<OptionSpec> specs = {
      {"noise_std", OptionType::kDouble, "sigma of Gaussian noise on every observation"},
      {"perturb_pos_amp", OptionType::kDouble, "amplitude A (m) of P(t) = A sin(2 pi f t) on cart position"},
      {"perturb_vel_amp", OptionType::kDouble, "amplitude A (m/s) of P(t) on cart velocity"},
      {"perturb_freq_min", OptionType::kDouble, "lower bound (Hz) of f ~ U[min, max], per episode"},
      {"perturb_freq_max", OptionType::kDouble, "upper bound (Hz) of f ~ U[min, max], per episode"},
      {"drag_coef", OptionType::kDouble, "C_d of the drag force F_d = -C_d v |v| added to F"},
      {"mask_velocity", OptionType::kBool, "observe only cart position and pole angle"},
      {"max_episode_steps", OptionType::kInt, "truncation limit in steps"},
      {"regimes", OptionType::kString,
       "parameter schedule 'EPISODE:PARAM=VALUE;...' (PARAM: masspole, length, force_mag)"},
      {"normalize", OptionType::kBool,
       "normalise observations with a running mean/variance (agent side, saved in checkpoints)"},
  };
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

EnvSettings resolve_env(const std::string& name, const std::map<std::string, std::string>& overrides) {
  const EnvSpec& spec = find_env(name);
  EnvSettings env{spec.name, spec.defaults, spec.normalize};
  auto& o = env.options;
  for (const auto& [key, text] : overrides) {
    if (key == "noise_std")
      o.noise_std = parse_double(key, text);
    else if (key == "perturb_pos_amp")
      o.perturb_pos_amp = parse_double(key, text);
    else if (key == "perturb_vel_amp")
      o.perturb_vel_amp = parse_double(key, text);
    else if (key == "perturb_freq_min")
      o.perturb_freq_min = parse_double(key, text);
    else if (key == "perturb_freq_max")
      o.perturb_freq_max = parse_double(key, text);
    else if (key == "drag_coef")
      o.drag_coef = parse_double(key, text);
    else if (key == "mask_velocity")
      o.mask_velocity = parse_bool(key, text);
    else if (key == "max_episode_steps")
      o.max_episode_steps = parse_int(key, text);
    else if (key == "regimes")
      o.regimes = parse_regimes(text);
    else if (key == "normalize")
      env.normalize = parse_bool(key, text);
    else
      throw std::invalid_argument("unknown environment option 'env." + key + "'");
  }
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("env.") + e.what());
  }
  return env;
}

std::string option_value(const EnvSettings& env, const std::string& key) {
  const auto& o = env.options;
  if (key == "noise_std") return fmt_double(o.noise_std);
  if (key == "perturb_pos_amp") return fmt_double(o.perturb_pos_amp);
  if (key == "perturb_vel_amp") return fmt_double(o.perturb_vel_amp);
  if (key == "perturb_freq_min") return fmt_double(o.perturb_freq_min);
  if (key == "perturb_freq_max") return fmt_double(o.perturb_freq_max);
  if (key == "drag_coef") return fmt_double(o.drag_coef);
  if (key == "mask_velocity") return o.mask_velocity ? "true" : "false";
  if (key == "max_episode_steps") return std::to_string(o.max_episode_steps);
  if (key == "regimes") return format_regimes(o.regimes);
  if (key == "normalize") return env.normalize ? "true" : "false";
  throw std::invalid_argument("unknown environment option 'env." + key + "'");
}

}  // namespace exac::envs
