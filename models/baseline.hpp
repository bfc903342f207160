#pragma once
// The paper's baseline actor-critic: separate MLP actor and critic on the
// newest observation only.
#include <torch/nn/modules/container/sequential.h>

#include "models/actor_critic.hpp"

namespace exac::models {

class BaselineImpl : public ActorCriticImpl {
 public:
  explicit BaselineImpl(const ModelSpec& spec);
  PolicyOutput forward(const torch::Tensor& window, const torch::Tensor& mask) override;
  const ModelSpec& spec() const override { return spec_; }

 private:
  ModelSpec spec_;
  torch::nn::Sequential actor_{nullptr}, critic_{nullptr};
};

}  // namespace exac::models
