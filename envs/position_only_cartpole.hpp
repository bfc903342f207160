#pragma once
// POPGym's PositionOnlyCartPole and NoisyPositionOnlyCartPole (github
// proroklab/popgym, popgym/envs/position_only_cartpole.py and
// noisy_position_only_cartpole.py): Gymnasium's CartPole observed as cart
// position and pole angle only, rewarded 1/length per step so that a return
// of 1 means the pole stayed up for the whole episode; the noisy variant adds
// Gaussian noise to both and clips them to the observation space (twice the
// termination thresholds). docs/memory_tasks.md.
#include <cstdint>
#include <string>
#include <vector>

#include "envs/card_games.hpp"
#include "envs/cartpole.hpp"

namespace exac::envs {

class PositionOnlyCartPole final : public Env {
 public:
  static constexpr const char* kFamily = "PositionOnlyCartPole";
  static std::vector<OptionSpec> options();
  PositionOnlyCartPole(const EnvSettings& settings, uint64_t seed);
  // Plain: 200, 400 or 600 steps. Noisy: 200 steps, noise sigma 0.1, 0.2 or 0.3.
  explicit PositionOnlyCartPole(Difficulty difficulty = Difficulty::kEasy, bool noisy = false,
                                uint64_t seed = 0);

  int observation_size() const override { return 2; }
  std::vector<std::string> observation_names() const override { return cartpole_.observation_names(); }
  std::vector<std::string> action_names() const override { return cartpole_.action_names(); }
  std::vector<std::string> state_names() const override { return cartpole_.state_names(); }

  void reset(uint64_t seed, float* observation) override;
  void reset(float* observation) override;
  void reset_to(const std::vector<double>& physical, float* observation) override;
  StepResult step(int action, float* observation) override;

  int64_t time_limit() const override { return cartpole_.time_limit(); }
  std::vector<double> physical_state() const override { return cartpole_.physical_state(); }
  // CartPole's: the state, the velocities unobserved, then its parameters.
  std::vector<GroundTruthVariable> ground_truth_variables() const override {
    return cartpole_.ground_truth_variables();
  }
  std::vector<double> ground_truth() const override { return cartpole_.ground_truth(); }
  EnvState state() const override { return cartpole_.state(); }
  void set_state(const EnvState& state) override { cartpole_.set_state(state); }

 private:
  void clip(float* observation) const;

  bool noisy_;
  CartPole cartpole_;  // masked velocities, POPGym's length, the noise if noisy
};

}  // namespace exac::envs
