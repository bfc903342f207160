#include "envs/position_only_cartpole.hpp"

#include <algorithm>
#include <cmath>

namespace exac::envs {
namespace {

CartPoleOptions position_only(Difficulty difficulty, bool noisy) {
  CartPoleOptions o;
  o.mask_velocity = true;
  if (noisy) {
    o.noise_std = difficulty == Difficulty::kEasy ? 0.1 : difficulty == Difficulty::kMedium ? 0.2 : 0.3;
    o.max_episode_steps = 200;
  } else {
    o.max_episode_steps = difficulty == Difficulty::kEasy     ? 200
                          : difficulty == Difficulty::kMedium ? 400
                                                              : 600;
  }
  return o;
}

}  // namespace

std::vector<OptionSpec> PositionOnlyCartPole::options() {
  return {
      difficulty_option("200, 400 or 600 steps; noisy: 200 steps with sigma 0.1, 0.2 or 0.3"),
      {"noisy", OptionType::kBool,
       "add Gaussian noise to the observation, clipped to the observation space (NoisyPositionOnlyCartPole)",
       "false"}};
}

PositionOnlyCartPole::PositionOnlyCartPole(const EnvSettings& settings, uint64_t seed)
    : PositionOnlyCartPole(parse_difficulty(settings.text("difficulty")), settings.flag("noisy"), seed) {}

PositionOnlyCartPole::PositionOnlyCartPole(Difficulty difficulty, bool noisy, uint64_t seed)
    : noisy_(noisy), cartpole_(position_only(difficulty, noisy), seed) {}

void PositionOnlyCartPole::reset(uint64_t seed, float* observation) {
  cartpole_.reset(seed, observation);
  clip(observation);
}

void PositionOnlyCartPole::reset(float* observation) {
  cartpole_.reset(observation);
  clip(observation);
}

void PositionOnlyCartPole::reset_to(const std::vector<double>& physical, float* observation) {
  cartpole_.reset_to(physical, observation);
  clip(observation);
}

StepResult PositionOnlyCartPole::step(int action, float* observation) {
  StepResult r = cartpole_.step(action, observation);
  clip(observation);
  // POPGym's reward_transform: Gymnasium's reward 1 becomes 1/length (0,
  // which Gymnasium gives only after an ended episode, would become -1).
  r.reward = r.reward == 0.0 ? -1.0 : 1.0 / static_cast<double>(cartpole_.time_limit());
  return r;
}

void PositionOnlyCartPole::clip(float* observation) const {
  if (!noisy_) return;  // POPGym clips only the noisy variant
  const auto x = static_cast<float>(2 * kXThreshold), theta = static_cast<float>(2 * kThetaThreshold);
  observation[0] = std::clamp(observation[0], -x, x);
  observation[1] = std::clamp(observation[1], -theta, theta);
}

}  // namespace exac::envs
