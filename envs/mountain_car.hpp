#pragma once
// MountainCar-v0 with Gymnasium's exact semantics, plus velocity masking and
// observation noise. Reference: gymnasium/envs/classic_control/mountain_car.py;
// equations and order of operations in docs/environments.md.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "envs/env.hpp"
#include "src/common/rng.hpp"

namespace exac::envs {

class MountainCar final : public Env {
 public:
  static constexpr const char* kFamily = "MountainCar";
  static std::vector<OptionSpec> options() { return {}; }  // only the common ones
  static CommonOptions defaults() {
    CommonOptions o;
    o.max_episode_steps = 200;
    return o;
  }

  explicit MountainCar(CommonOptions options = defaults(), uint64_t seed = 0);
  MountainCar(const EnvSettings& settings, uint64_t seed) : MountainCar(CommonOptions::from(settings), seed) {}

  // [position, velocity]; masked: position only.
  int observation_size() const override { return options_.mask_velocity ? 1 : 2; }
  std::vector<std::string> observation_names() const override;
  std::vector<std::string> action_names() const override { return {"push_left", "no_push", "push_right"}; }
  std::vector<std::string> state_names() const override { return {"position", "velocity"}; }

  void reset(uint64_t seed, float* observation) override;
  // position ~ U(-0.6, -0.4), velocity 0.
  void reset(float* observation) override;
  void reset_to(const std::vector<double>& physical, float* observation) override;
  // action in {0, 1, 2}: accelerate left, none, right.
  StepResult step(int action, float* observation) override;

  int64_t time_limit() const override { return options_.max_episode_steps; }
  std::vector<double> physical_state() const override { return {s_.begin(), s_.end()}; }
  std::vector<GroundTruthVariable> ground_truth_variables() const override {
    return state_variables(state_names(), {false, true}, options_.mask_velocity);
  }
  EnvState state() const override;
  void set_state(const EnvState& state) override;

 private:
  void begin_episode(float* observation);
  void observe(float* observation);

  CommonOptions options_;
  std::array<double, 2> s_{};  // position, velocity
  EnvState book_;              // steps, episodes, needs_reset
  Rng rng_;
};

}  // namespace exac::envs
