#include "envs/mountain_car.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace exac::envs {
namespace {

constexpr double kMinPosition = -1.2, kMaxPosition = 0.6, kMaxSpeed = 0.07;
constexpr double kGoalPosition = 0.5, kGoalVelocity = 0.0;
constexpr double kForce = 0.001, kGravity = 0.0025;

}  // namespace

MountainCar::MountainCar(CommonOptions options, uint64_t seed) : options_(options), rng_(seed) {
  options_.validate();
}

std::vector<std::string> MountainCar::observation_names() const {
  if (options_.mask_velocity) return {"position"};
  return {"position", "velocity"};
}

void MountainCar::reset(uint64_t seed, float* observation) {
  rng_.seed_with(seed);
  reset(observation);
}

void MountainCar::reset(float* observation) {
  s_ = {rng_.uniform(-0.6, -0.4), 0.0};
  begin_episode(observation);
}

void MountainCar::reset_to(const std::vector<double>& physical, float* observation) {
  check_initial_state(physical, s_.size());
  std::copy(physical.begin(), physical.end(), s_.begin());
  begin_episode(observation);
}

void MountainCar::begin_episode(float* observation) {
  start_episode(book_);
  observe(observation);
}

StepResult MountainCar::step(int action, float* observation) {
  check_step("MountainCar", book_, action, 3);
  auto& [position, velocity] = s_;
  velocity += (action - 1) * kForce + std::cos(3 * position) * (-kGravity);
  velocity = std::clamp(velocity, -kMaxSpeed, kMaxSpeed);
  position += velocity;
  position = std::clamp(position, kMinPosition, kMaxPosition);
  if (position == kMinPosition && velocity < 0) velocity = 0;
  ++book_.steps;
  StepResult r;
  r.terminated = position >= kGoalPosition && velocity >= kGoalVelocity;
  r.reward = -1.0;
  r.truncated = book_.steps >= options_.max_episode_steps;
  book_.needs_reset = r.terminated || r.truncated;
  observe(observation);
  return r;
}

void MountainCar::observe(float* observation) {
  const double sigma = options_.noise_std;
  auto noisy = [&](double v) { return static_cast<float>(sigma > 0.0 ? v + sigma * rng_.normal() : v); };
  observation[0] = noisy(s_[0]);
  if (!options_.mask_velocity) observation[1] = noisy(s_[1]);
}

EnvState MountainCar::state() const { return save_plain_state(s_, book_, rng_); }

void MountainCar::set_state(const EnvState& state) { restore_plain_state("MountainCar", state, s_, book_, rng_); }

}  // namespace exac::envs
