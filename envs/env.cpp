#include "envs/env.hpp"

#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace exac::envs {
namespace {

const std::string& lookup(const EnvSettings& s, const std::string& key) {
  const auto it = s.options.find(key);
  if (it == s.options.end()) throw std::logic_error("environment " + s.name + " has no option '" + key + "'");
  return it->second;
}

void require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument(message);
}

}  // namespace

double EnvSettings::number(const std::string& key) const { return std::strtod(lookup(*this, key).c_str(), nullptr); }

int64_t EnvSettings::integer(const std::string& key) const {
  return std::strtoll(lookup(*this, key).c_str(), nullptr, 10);
}

bool EnvSettings::flag(const std::string& key) const { return lookup(*this, key) == "true"; }

const std::string& EnvSettings::text(const std::string& key) const { return lookup(*this, key); }

CommonOptions CommonOptions::from(const EnvSettings& settings) {
  CommonOptions o;
  o.noise_std = settings.number("noise_std");
  o.mask_velocity = settings.flag("mask_velocity");
  o.max_episode_steps = settings.integer("max_episode_steps");
  o.validate();
  return o;
}

void CommonOptions::validate() const {
  require(std::isfinite(noise_std) && noise_std >= 0,
          "noise_std must be a finite number >= 0, got " + std::to_string(noise_std));
  require(max_episode_steps > 0, "max_episode_steps must be > 0, got " + std::to_string(max_episode_steps));
}

void check_step(const char* env, bool needs_reset, int64_t episodes, int action, int num_actions) {
  if (needs_reset)
    throw std::logic_error(std::string(env) + (episodes == 0
                                                   ? ": step() called before reset()"
                                                   : ": step() called after the episode ended; call reset()"));
  if (action < 0 || action >= num_actions)
    throw std::invalid_argument(std::string(env) + ": action must be in [0, " + std::to_string(num_actions - 1) +
                                "], got " + std::to_string(action));
}

void check_step(const char* env, const EnvState& book, const double* action, int size) {
  check_step(env, book.needs_reset, book.episodes, 0, 1);
  for (int i = 0; i < size; ++i)
    if (!std::isfinite(action[i]))
      throw std::invalid_argument(std::string(env) + ": action value " + std::to_string(i) +
                                  " is not finite");
}

StepResult Env::step(const double* /*action*/, float* /*observation*/) {
  throw std::logic_error("this environment takes discrete actions (an index), not values");
}

std::vector<GroundTruthVariable> state_variables(const std::vector<std::string>& names,
                                                 const std::vector<bool>& is_velocity, bool mask_velocity) {
  std::vector<GroundTruthVariable> out;
  for (size_t i = 0; i < names.size(); ++i) out.push_back({names[i], !(mask_velocity && is_velocity[i])});
  return out;
}

void check_initial_state(const std::vector<double>& physical, size_t size) {
  require(physical.size() == size, "initial state must have " + std::to_string(size) + " values, got " +
                                       std::to_string(physical.size()));
  for (double v : physical) require(std::isfinite(v), "initial state must be finite, got " + std::to_string(v));
}

}  // namespace exac::envs
