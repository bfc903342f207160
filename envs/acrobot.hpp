#pragma once
// Acrobot-v1 with Gymnasium's exact semantics ("book" dynamics, its own rk4
// over one step of 0.2 s, wrap and bound), plus velocity masking and
// observation noise. Reference: gymnasium/envs/classic_control/acrobot.py;
// equations and order of operations in docs/environments.md.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "envs/env.hpp"
#include "src/common/rng.hpp"

namespace exac::envs {

class Acrobot final : public Env {
 public:
  static constexpr const char* kFamily = "Acrobot";
  static std::vector<OptionSpec> options() { return {}; }  // only the common ones

  explicit Acrobot(CommonOptions options = {}, uint64_t seed = 0);
  Acrobot(const EnvSettings& settings, uint64_t seed) : Acrobot(CommonOptions::from(settings), seed) {}

  // [cos th1, sin th1, cos th2, sin th2, th1_dot, th2_dot]; masked: the first four.
  int observation_size() const override { return options_.mask_velocity ? 4 : 6; }
  std::vector<std::string> observation_names() const override;
  std::vector<std::string> action_names() const override { return {"torque_-1", "torque_0", "torque_+1"}; }
  std::vector<std::string> state_names() const override { return {"theta1", "theta2", "theta1_dot", "theta2_dot"}; }

  void reset(uint64_t seed, float* observation) override;
  // th1, th2, th1_dot, th2_dot ~ U(-0.1, 0.1), rounded to float32 as Gymnasium's reset.
  void reset(float* observation) override;
  void reset_to(const std::vector<double>& physical, float* observation) override;
  // action in {0, 1, 2}: torque -1, 0, +1 on the joint between the links.
  StepResult step(int action, float* observation) override;

  int64_t time_limit() const override { return options_.max_episode_steps; }
  std::vector<double> physical_state() const override { return {s_.begin(), s_.end()}; }
  std::vector<GroundTruthVariable> ground_truth_variables() const override {
    return state_variables(state_names(), {false, false, true, true}, options_.mask_velocity);
  }
  EnvState state() const override;
  void set_state(const EnvState& state) override;

 private:
  void begin_episode(float* observation);
  void observe(float* observation);

  CommonOptions options_;
  std::array<double, 4> s_{};
  EnvState book_;  // steps, episodes, needs_reset (physical and rng live in s_ and rng_)
  Rng rng_;
};

}  // namespace exac::envs
