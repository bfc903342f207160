#include "models/baseline.hpp"

#include <torch/nn/init.h>
#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/linear.h>

#include <cmath>
#include <stdexcept>

namespace exac::models {
namespace {

// Orthogonal weights and zero biases (as CleanRL and Stable-Baselines3 do):
// gain sqrt(2) in hidden layers, `out_gain` on the output layer.
torch::nn::Sequential mlp(const ModelSpec& s, int64_t out, double out_gain) {
  torch::nn::Sequential seq;
  int64_t in = s.observation_size * (s.kind == ModelKind::kFramestack ? s.window : 1);
  const double hidden_gain = std::sqrt(2.0);
  auto linear = [](int64_t a, int64_t b, double gain) {
    torch::nn::Linear l(a, b);
    torch::NoGradGuard no_grad;
    torch::nn::init::orthogonal_(l->weight, gain);
    torch::nn::init::zeros_(l->bias);
    return l;
  };
  for (int64_t i = 0; i < s.layers; ++i) {
    seq->push_back(linear(in, s.hidden, hidden_gain));
    if (s.activation == "relu")
      seq->push_back(torch::nn::ReLU());
    else
      seq->push_back(torch::nn::Tanh());
    in = s.hidden;
  }
  seq->push_back(linear(in, out, out_gain));
  return seq;
}

}  // namespace

BaselineImpl::BaselineImpl(const ModelSpec& spec) : spec_(spec) {
  if (spec.activation != "tanh" && spec.activation != "relu")
    throw std::invalid_argument("model.activation must be tanh or relu, got '" + spec.activation + "'");
  actor_ = register_module("actor", mlp(spec, spec.num_actions, /*out_gain=*/0.01));
  critic_ = register_module("critic", mlp(spec, 1, /*out_gain=*/1.0));
  register_action_parameters(spec);
}

PolicyOutput BaselineImpl::forward(const torch::Tensor& window, const torch::Tensor& mask) {
  TORCH_CHECK(window.dim() == 3 && window.size(2) == spec_.observation_size, "expected window [B, T, ",
              spec_.observation_size, "], got ", window.sizes());
  TORCH_CHECK(mask.dim() == 2 && mask.size(0) == window.size(0) && mask.size(1) == window.size(1),
              "expected mask [B, T], got ", mask.sizes());
  torch::Tensor obs;
  if (spec_.kind == ModelKind::kFramestack) {
    TORCH_CHECK(window.size(1) == spec_.window, "expected a window of ", spec_.window, " steps, got ",
                window.size(1));
    obs = (window * mask.unsqueeze(2)).reshape({window.size(0), window.size(1) * window.size(2)});  // [B, T*F]
  } else {
    obs = window.select(1, window.size(1) - 1);  // newest: [B, F]
  }
  PolicyOutput out;
  out.logits = actor_->forward(obs);
  out.value = critic_->forward(obs).squeeze(-1);
  return out;
}

}  // namespace exac::models
