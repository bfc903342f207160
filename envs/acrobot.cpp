#include "envs/acrobot.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace exac::envs {
namespace {

constexpr double kPi = 3.14159265358979323846;  // math.pi
constexpr double kDt = 0.2;
constexpr double kLinkLength1 = 1.0, kLinkMass1 = 1.0, kLinkMass2 = 1.0;
constexpr double kLinkComPos1 = 0.5, kLinkComPos2 = 0.5, kLinkMoi = 1.0;
constexpr double kMaxVel1 = 4 * kPi, kMaxVel2 = 9 * kPi;
constexpr double kGravity = 9.8;

using Augmented = std::array<double, 5>;  // th1, th2, th1_dot, th2_dot, torque

// Gymnasium's _dsdt, book variant, term by term in its order of operations
// (Python evaluates left to right; x**2 on a float64 is x * x).
Augmented dsdt(const Augmented& y) {
  const double m1 = kLinkMass1, m2 = kLinkMass2, l1 = kLinkLength1;
  const double lc1 = kLinkComPos1, lc2 = kLinkComPos2, I1 = kLinkMoi, I2 = kLinkMoi, g = kGravity;
  const double a = y[4];
  const double theta1 = y[0], theta2 = y[1], dtheta1 = y[2], dtheta2 = y[3];
  const double d1 = m1 * (lc1 * lc1) + m2 * (l1 * l1 + lc2 * lc2 + 2 * l1 * lc2 * std::cos(theta2)) + I1 + I2;
  const double d2 = m2 * (lc2 * lc2 + l1 * lc2 * std::cos(theta2)) + I2;
  const double phi2 = m2 * lc2 * g * std::cos(theta1 + theta2 - kPi / 2.0);
  const double phi1 = -m2 * l1 * lc2 * (dtheta2 * dtheta2) * std::sin(theta2) -
                      2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * std::sin(theta2) +
                      (m1 * lc1 + m2 * l1) * g * std::cos(theta1 - kPi / 2) + phi2;
  const double ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * (dtheta1 * dtheta1) * std::sin(theta2) - phi2) /
                          (m2 * (lc2 * lc2) + I2 - (d2 * d2) / d1);
  const double ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
  return {dtheta1, dtheta2, ddtheta1, ddtheta2, 0.0};
}

// Gymnasium's rk4 over t = [0, dt]: one classical Runge-Kutta step.
Augmented rk4(const Augmented& y0) {
  const double dt = kDt - 0.0;
  const double dt2 = dt / 2.0;
  auto shifted = [&y0](double h, const Augmented& k) {
    Augmented y;
    for (size_t i = 0; i < y.size(); ++i) y[i] = y0[i] + h * k[i];
    return y;
  };
  const Augmented k1 = dsdt(y0);
  const Augmented k2 = dsdt(shifted(dt2, k1));
  const Augmented k3 = dsdt(shifted(dt2, k2));
  const Augmented k4 = dsdt(shifted(dt, k3));
  Augmented out;
  for (size_t i = 0; i < out.size(); ++i) out[i] = y0[i] + dt / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
  return out;
}

// Gymnasium's wrap: into [m, M] by whole turns, unlike bound which clips.
double wrap(double x, double m, double M) {
  const double diff = M - m;
  while (x > M) x = x - diff;
  while (x < m) x = x + diff;
  return x;
}

double bound(double x, double m, double M) { return std::min(std::max(x, m), M); }

}  // namespace

Acrobot::Acrobot(CommonOptions options, uint64_t seed) : options_(options), rng_(seed) { options_.validate(); }

std::vector<std::string> Acrobot::observation_names() const {
  std::vector<std::string> names = {"cos_theta1", "sin_theta1", "cos_theta2", "sin_theta2"};
  if (!options_.mask_velocity) {
    names.emplace_back("theta1_dot");
    names.emplace_back("theta2_dot");
  }
  return names;
}

void Acrobot::reset(uint64_t seed, float* observation) {
  rng_.seed_with(seed);
  reset(observation);
}

void Acrobot::reset(float* observation) {
  for (auto& v : s_) v = static_cast<double>(static_cast<float>(rng_.uniform(-0.1, 0.1)));
  begin_episode(observation);
}

void Acrobot::reset_to(const std::vector<double>& physical, float* observation) {
  check_initial_state(physical, s_.size());
  std::copy(physical.begin(), physical.end(), s_.begin());
  begin_episode(observation);
}

void Acrobot::begin_episode(float* observation) {
  start_episode(book_);
  observe(observation);
}

StepResult Acrobot::step(int action, float* observation) {
  check_step("Acrobot", book_, action, 3);
  const double torque = action == 0 ? -1.0 : action == 1 ? 0.0 : 1.0;
  const Augmented ns = rk4({s_[0], s_[1], s_[2], s_[3], torque});
  s_[0] = wrap(ns[0], -kPi, kPi);
  s_[1] = wrap(ns[1], -kPi, kPi);
  s_[2] = bound(ns[2], -kMaxVel1, kMaxVel1);
  s_[3] = bound(ns[3], -kMaxVel2, kMaxVel2);
  ++book_.steps;
  StepResult r;
  r.terminated = -std::cos(s_[0]) - std::cos(s_[1] + s_[0]) > 1.0;
  r.reward = r.terminated ? 0.0 : -1.0;
  r.truncated = book_.steps >= options_.max_episode_steps;
  book_.needs_reset = r.terminated || r.truncated;
  observe(observation);
  return r;
}

void Acrobot::observe(float* observation) {
  const double sigma = options_.noise_std;
  auto noisy = [&](double v) { return static_cast<float>(sigma > 0.0 ? v + sigma * rng_.normal() : v); };
  observation[0] = noisy(std::cos(s_[0]));
  observation[1] = noisy(std::sin(s_[0]));
  observation[2] = noisy(std::cos(s_[1]));
  observation[3] = noisy(std::sin(s_[1]));
  if (!options_.mask_velocity) {
    observation[4] = noisy(s_[2]);
    observation[5] = noisy(s_[3]);
  }
}

EnvState Acrobot::state() const { return save_plain_state(s_, book_, rng_); }

void Acrobot::set_state(const EnvState& state) { restore_plain_state("Acrobot", state, s_, book_, rng_); }

}  // namespace exac::envs
