#include "envs/continuous_control.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace exac::envs {
namespace {

constexpr double kPi = 3.14159265358979323846;

[[noreturn]] void discrete_step(const char* env) {
  throw std::logic_error(std::string(env) + " takes a continuous action (a value), not an index");
}

// NumPy's float modulo (the result has the divisor's sign), as Gymnasium's angle_normalize uses it.
double floor_mod(double a, double b) {
  double m = std::fmod(a, b);
  if (m != 0.0 && ((b < 0) != (m < 0))) m += b;
  return m;
}

double angle_normalize(double x) { return floor_mod(x + kPi, 2 * kPi) - kPi; }

// Pendulum-v1's constants (pendulum.py).
constexpr double kMaxSpeed = 8.0, kDt = 0.05, kMass = 1.0, kLength = 1.0;

// MountainCarContinuous-v0's (continuous_mountain_car.py).
constexpr double kMinPosition = -1.2, kMaxPosition = 0.6, kCarMaxSpeed = 0.07;
constexpr double kGoalPosition = 0.45, kGoalVelocity = 0.0, kPower = 0.0015;

}  // namespace

// --- Pendulum-v1 -------------------------------------------------------------

std::vector<OptionSpec> Pendulum::options() {
  return {{"g", OptionType::kDouble, "acceleration of gravity (m/s^2), Gymnasium's g", "10"}};
}

Pendulum::Pendulum(CommonOptions options, double gravity, uint64_t seed)
    : options_(options), g_(gravity), rng_(seed) {
  options_.validate();
  if (!std::isfinite(g_) || g_ < 0)
    throw std::invalid_argument("g must be a finite number >= 0, got " + std::to_string(g_));
}

std::vector<std::string> Pendulum::observation_names() const {
  if (options_.mask_velocity) return {"cos_theta", "sin_theta"};
  return {"cos_theta", "sin_theta", "theta_dot"};
}

void Pendulum::reset(uint64_t seed, float* observation) {
  rng_.seed_with(seed);
  reset(observation);
}

void Pendulum::reset(float* observation) {
  const double theta = rng_.uniform(-kPi, kPi);
  s_ = {theta, rng_.uniform(-1.0, 1.0)};
  start_episode(book_);
  observe(observation);
}

void Pendulum::reset_to(const std::vector<double>& physical, float* observation) {
  check_initial_state(physical, s_.size());
  std::copy(physical.begin(), physical.end(), s_.begin());
  start_episode(book_);
  observe(observation);
}

StepResult Pendulum::step(int /*action*/, float* /*observation*/) { discrete_step("Pendulum"); }

StepResult Pendulum::step(const double* action, float* observation) {
  check_step("Pendulum", book_, action, 1);
  auto& [th, thdot] = s_;
  const double u = std::clamp(action[0], -kMaxTorque, kMaxTorque);
  const double costs = std::pow(angle_normalize(th), 2) + 0.1 * std::pow(thdot, 2) + 0.001 * std::pow(u, 2);
  double newthdot =
      thdot + (3 * g_ / (2 * kLength) * std::sin(th) + 3.0 / (kMass * std::pow(kLength, 2)) * u) * kDt;
  newthdot = std::clamp(newthdot, -kMaxSpeed, kMaxSpeed);
  const double newth = th + newthdot * kDt;
  s_ = {newth, newthdot};
  ++book_.steps;
  StepResult r;
  r.reward = -costs;
  r.terminated = false;  // Pendulum never terminates: its episodes are truncated
  r.truncated = book_.steps >= options_.max_episode_steps;
  book_.needs_reset = r.truncated;
  observe(observation);
  return r;
}

void Pendulum::observe(float* observation) {
  const double sigma = options_.noise_std;
  auto noisy = [&](double v) { return static_cast<float>(sigma > 0.0 ? v + sigma * rng_.normal() : v); };
  // Gymnasium computes cos and sin in float64 and stores float32, as here.
  observation[0] = noisy(std::cos(s_[0]));
  observation[1] = noisy(std::sin(s_[0]));
  if (!options_.mask_velocity) observation[2] = noisy(s_[1]);
}

EnvState Pendulum::state() const { return save_plain_state(s_, book_, rng_); }

void Pendulum::set_state(const EnvState& state) { restore_plain_state("Pendulum", state, s_, book_, rng_); }

// --- MountainCarContinuous-v0 ------------------------------------------------

MountainCarContinuous::MountainCarContinuous(CommonOptions options, uint64_t seed)
    : options_(options), rng_(seed) {
  options_.validate();
}

std::vector<std::string> MountainCarContinuous::observation_names() const {
  if (options_.mask_velocity) return {"position"};
  return {"position", "velocity"};
}

void MountainCarContinuous::reset(uint64_t seed, float* observation) {
  rng_.seed_with(seed);
  reset(observation);
}

void MountainCarContinuous::reset(float* observation) {
  s_ = {rng_.uniform(-0.6, -0.4), 0.0};
  start_episode(book_);
  observe(observation);
}

void MountainCarContinuous::reset_to(const std::vector<double>& physical, float* observation) {
  check_initial_state(physical, s_.size());
  std::copy(physical.begin(), physical.end(), s_.begin());
  start_episode(book_);
  observe(observation);
}

StepResult MountainCarContinuous::step(int /*action*/, float* /*observation*/) {
  discrete_step("MountainCarContinuous");
}

StepResult MountainCarContinuous::step(const double* action, float* observation) {
  check_step("MountainCarContinuous", book_, action, 1);
  double position = s_[0], velocity = s_[1];
  const double force = std::min(std::max(action[0], -1.0), 1.0);
  velocity += force * kPower - 0.0025 * std::cos(3 * position);
  if (velocity > kCarMaxSpeed) velocity = kCarMaxSpeed;
  if (velocity < -kCarMaxSpeed) velocity = -kCarMaxSpeed;
  position += velocity;
  if (position > kMaxPosition) position = kMaxPosition;
  if (position < kMinPosition) position = kMinPosition;
  if (position == kMinPosition && velocity < 0) velocity = 0;
  StepResult r;
  r.terminated = position >= kGoalPosition && velocity >= kGoalVelocity;
  r.reward = r.terminated ? 100.0 : 0.0;
  r.reward -= std::pow(action[0], 2) * 0.1;  // the action as given, not clipped (Gymnasium's rule)
  // Gymnasium keeps the state as float32 between steps.
  s_ = {static_cast<double>(static_cast<float>(position)), static_cast<double>(static_cast<float>(velocity))};
  ++book_.steps;
  r.truncated = book_.steps >= options_.max_episode_steps;
  book_.needs_reset = r.terminated || r.truncated;
  observe(observation);
  return r;
}

void MountainCarContinuous::observe(float* observation) {
  const double sigma = options_.noise_std;
  auto noisy = [&](double v) { return static_cast<float>(sigma > 0.0 ? v + sigma * rng_.normal() : v); };
  observation[0] = noisy(s_[0]);
  if (!options_.mask_velocity) observation[1] = noisy(s_[1]);
}

EnvState MountainCarContinuous::state() const { return save_plain_state(s_, book_, rng_); }

void MountainCarContinuous::set_state(const EnvState& state) {
  restore_plain_state("MountainCarContinuous", state, s_, book_, rng_);
}

}  // namespace exac::envs
