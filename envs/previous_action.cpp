#include "envs/previous_action.hpp"

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

namespace exac::envs {
namespace {

class PreviousAction final : public Env {
 public:
  explicit PreviousAction(std::unique_ptr<Env> inner)
      : inner_(std::move(inner)),
        own_(inner_->observation_size()),
        actions_(inner_->num_actions()),
        continuous_(inner_->continuous_actions()) {}

  int observation_size() const override { return own_ + actions_ + 1; }
  std::vector<std::string> observation_names() const override {
    auto names = inner_->observation_names();
    for (const auto& a : inner_->action_names()) names.push_back("previous_action=" + a);
    names.push_back("first_step");
    return names;
  }
  std::vector<std::string> action_names() const override { return inner_->action_names(); }
  ActionSpace action_space() const override { return inner_->action_space(); }
  std::vector<std::string> state_names() const override { return inner_->state_names(); }

  void reset(uint64_t seed, float* observation) override {
    inner_->reset(seed, observation);
    append(0, true, observation);
  }
  void reset(float* observation) override {
    inner_->reset(observation);
    append(0, true, observation);
  }
  void reset_to(const std::vector<double>& physical, float* observation) override {
    inner_->reset_to(physical, observation);
    append(0, true, observation);
  }
  StepResult step(int action, float* observation) override {
    const StepResult r = inner_->step(action, observation);  // checks the action
    append(action, false, observation);
    return r;
  }
  // A continuous action: its values as the environment applied them (clipped to the bounds).
  StepResult step(const double* action, float* observation) override {
    const StepResult r = inner_->step(action, observation);  // checks the action
    const ActionSpace space = inner_->action_space();
    float* tail = observation + own_;
    for (int i = 0; i < actions_; ++i)
      tail[i] = static_cast<float>(std::clamp(action[i], space.low[i], space.high[i]));
    tail[actions_] = 0.0f;
    return r;
  }

  int64_t time_limit() const override { return inner_->time_limit(); }
  std::vector<double> physical_state() const override { return inner_->physical_state(); }
  std::vector<GroundTruthVariable> ground_truth_variables() const override {
    return inner_->ground_truth_variables();
  }
  std::vector<double> ground_truth() const override { return inner_->ground_truth(); }
  int64_t regime() const override { return inner_->regime(); }
  EnvSettings settings_in_force(const EnvSettings& own) const override {
    return inner_->settings_in_force(own);
  }

  // The appended features depend on the step just taken only, so the state is the inner one.
  EnvState state() const override { return inner_->state(); }
  void set_state(const EnvState& state) override { inner_->set_state(state); }

 private:
  void append(int action, bool first, float* observation) const {
    float* tail = observation + own_;
    std::fill(tail, tail + actions_ + 1, 0.0f);
    if (!continuous_) tail[action] = 1.0f;  // a continuous env: no action before the first step, zeros
    tail[actions_] = first ? 1.0f : 0.0f;
  }

  std::unique_ptr<Env> inner_;
  int own_, actions_;
  bool continuous_;
};

}  // namespace

std::unique_ptr<Env> with_previous_action(std::unique_ptr<Env> inner) {
  return std::make_unique<PreviousAction>(std::move(inner));
}

}  // namespace exac::envs
