#pragma once
// Gymnasium's classic-control tasks of continuous actions, with their exact
// semantics, plus velocity masking (RL Zoo's PendulumNoVel-v1 and
// MountainCarContinuousNoVel-v0) and observation noise. References:
// gymnasium/envs/classic_control/pendulum.py and continuous_mountain_car.py;
// equations and order of operations in docs/environments.md.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "envs/env.hpp"
#include "src/common/rng.hpp"

namespace exac::envs {

// Pendulum-v1: swing a pendulum up and hold it with a torque in [-2, 2] N m.
class Pendulum final : public Env {
 public:
  static constexpr const char* kFamily = "Pendulum";
  static std::vector<OptionSpec> options();  // g
  static CommonOptions defaults() {
    CommonOptions o;
    o.max_episode_steps = 200;
    return o;
  }

  Pendulum(CommonOptions options = defaults(), double gravity = 10.0, uint64_t seed = 0);
  Pendulum(const EnvSettings& settings, uint64_t seed)
      : Pendulum(CommonOptions::from(settings), settings.number("g"), seed) {}

  // [cos(theta), sin(theta), theta_dot]; masked: the first two.
  int observation_size() const override { return options_.mask_velocity ? 2 : 3; }
  std::vector<std::string> observation_names() const override;
  std::vector<std::string> action_names() const override { return {"torque"}; }
  ActionSpace action_space() const override { return {true, 1, {-kMaxTorque}, {kMaxTorque}}; }
  std::vector<std::string> state_names() const override { return {"theta", "theta_dot"}; }

  void reset(uint64_t seed, float* observation) override;
  // theta ~ U(-pi, pi), theta_dot ~ U(-1, 1).
  void reset(float* observation) override;
  void reset_to(const std::vector<double>& physical, float* observation) override;
  StepResult step(int action, float* observation) override;
  StepResult step(const double* action, float* observation) override;

  int64_t time_limit() const override { return options_.max_episode_steps; }
  std::vector<double> physical_state() const override { return {s_.begin(), s_.end()}; }
  std::vector<GroundTruthVariable> ground_truth_variables() const override {
    return state_variables(state_names(), {false, true}, options_.mask_velocity);
  }
  EnvState state() const override;
  void set_state(const EnvState& state) override;

  static constexpr double kMaxTorque = 2.0;

 private:
  void observe(float* observation);

  CommonOptions options_;
  double g_;
  std::array<double, 2> s_{};  // theta, theta_dot
  EnvState book_;
  Rng rng_;
};

// MountainCarContinuous-v0: drive an underpowered car up a hill with a force
// in [-1, 1]; reward 100 at the goal, less 0.1 a^2 per step.
class MountainCarContinuous final : public Env {
 public:
  static constexpr const char* kFamily = "MountainCarContinuous";
  static std::vector<OptionSpec> options() { return {}; }  // only the common ones
  static CommonOptions defaults() {
    CommonOptions o;
    o.max_episode_steps = 999;
    return o;
  }

  explicit MountainCarContinuous(CommonOptions options = defaults(), uint64_t seed = 0);
  MountainCarContinuous(const EnvSettings& settings, uint64_t seed)
      : MountainCarContinuous(CommonOptions::from(settings), seed) {}

  // [position, velocity]; masked: position only.
  int observation_size() const override { return options_.mask_velocity ? 1 : 2; }
  std::vector<std::string> observation_names() const override;
  std::vector<std::string> action_names() const override { return {"force"}; }
  ActionSpace action_space() const override { return {true, 1, {-1.0}, {1.0}}; }
  std::vector<std::string> state_names() const override { return {"position", "velocity"}; }

  void reset(uint64_t seed, float* observation) override;
  // position ~ U(-0.6, -0.4), velocity 0.
  void reset(float* observation) override;
  void reset_to(const std::vector<double>& physical, float* observation) override;
  StepResult step(int action, float* observation) override;
  StepResult step(const double* action, float* observation) override;

  int64_t time_limit() const override { return options_.max_episode_steps; }
  std::vector<double> physical_state() const override { return {s_.begin(), s_.end()}; }
  std::vector<GroundTruthVariable> ground_truth_variables() const override {
    return state_variables(state_names(), {false, true}, options_.mask_velocity);
  }
  EnvState state() const override;
  void set_state(const EnvState& state) override;

 private:
  void observe(float* observation);

  CommonOptions options_;
  std::array<double, 2> s_{};  // position, velocity (float32 values after a step, as Gymnasium keeps them)
  EnvState book_;
  Rng rng_;
};

}  // namespace exac::envs
