#pragma once
// The paper's baseline actor-critic: separate MLP actor and critic on the
// newest observation only; kind "framestack": the same MLPs on the whole
// window of model.window observations, flattened, padding zeroed (what
// Stable-Baselines3's VecFrameStack gives an MLP policy).
#include <torch/nn/modules/container/sequential.h>

#include "models/actor_critic.hpp"

namespace exac::models {

class BaselineImpl : public ActorCriticImpl {
 public:
  explicit BaselineImpl(const ModelSpec& spec);
  PolicyOutput forward(const torch::Tensor& window, const torch::Tensor& mask) override;
  const ModelSpec& spec() const override { return spec_; }
  std::string script_source(PathMode mode) const override;  // models/baseline_script.cpp
  int64_t window_length() const override { return spec_.kind == ModelKind::kFramestack ? spec_.window : 1; }

 private:
  ModelSpec spec_;
  torch::nn::Sequential actor_{nullptr}, critic_{nullptr};
};

}  // namespace exac::models
