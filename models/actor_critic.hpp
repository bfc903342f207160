#pragma once
// The interface every exac policy implements, and the model factory.
#include <torch/nn/module.h>

#include <memory>
#include <string>
#include <vector>

namespace exac::models {

// What a forward pass returns; fields are named, never positional.
struct PolicyOutput {
  torch::Tensor logits;  // [B, A] unnormalised action log-probabilities
  torch::Tensor value;   // [B] state-value estimate V(s)
};

struct ModelSpec {
  std::string kind = "baseline";
  int64_t observation_size = 4;
  int64_t num_actions = 2;
  int64_t hidden = 64;
  int64_t layers = 2;
  std::string activation = "tanh";
};

class ActorCriticImpl : public torch::nn::Module {
 public:
  // window: [B, T, F] normalised observations, oldest first, newest at T-1;
  // mask: [B, T], 1 for real steps. Models without memory read window[:, T-1].
  virtual PolicyOutput forward(const torch::Tensor& window, const torch::Tensor& mask) = 0;
  virtual const ModelSpec& spec() const = 0;
};

// Throws std::invalid_argument for an unknown kind (listing the known ones).
std::shared_ptr<ActorCriticImpl> make_model(const ModelSpec& spec);
std::vector<std::string> model_kinds();

}  // namespace exac::models
