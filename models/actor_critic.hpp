#pragma once
// The interface every exac policy implements, and the model factory.
#include <ATen/core/Generator.h>
#include <torch/nn/module.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace exac::models {

// Attention weights of one head (actor or critic).
struct Attention {
  torch::Tensor temporal;  // [B, T] softmax over real window steps (0 on padding), eq. 17
  torch::Tensor feature;   // [B, F] softmax over state variables
};

// What a forward pass returns; fields are named, never positional.
struct PolicyOutput {
  torch::Tensor logits;                         // [B, A] unnormalised action log-probabilities
  torch::Tensor value;                          // [B] state-value estimate V(s)
  Attention actor_attention, critic_attention;  // undefined tensors for the baseline
  // path name -> [B, H] the state of each path that ran at the newest step
  // (after its LayerNorm and projection: what the heads read there).
  std::map<std::string, torch::Tensor> hidden;
};

// What acting needs of a forward pass: the policy and the critic.
struct PolicyValue {
  torch::Tensor logits;  // [B, A]
  torch::Tensor value;   // [B]
};

// How a recurrent model's GRU is computed; the parameters are the same either
// way. kReference: LibTorch's GRU, the paper's equations, what every fast
// path is tested against. kFused: exac's own kernels (models/onednn_gru.hpp,
// docs/gru_kernels.md). Config and checkpoint names: reference, fused (their
// former names torch and onednn are read as these, in src/io/config.cpp).
enum class GruBackend { kReference, kFused };
const char* gru_backend_name(GruBackend backend);   // "reference" | "fused"
GruBackend parse_gru_backend(const std::string& name);  // std::invalid_argument for another name

struct ModelSpec {
  std::string kind = "baseline";  // baseline | model1 | model2 | model3 | model4
  int64_t observation_size = 4;
  int64_t num_actions = 2;
  int64_t hidden = 64;
  int64_t layers = 2;  // baseline: hidden layers per MLP
  std::string activation = "tanh";
  int64_t window = 8;       // recurrent models: observations per window
  double dropout = 0.0;     // on the attention context
  std::string mode = "bi";  // model4: bi | uni | dual (dual: both paths averaged, an ablation)
  GruBackend gru_backend = GruBackend::kReference;  // recurrent models
};

class ActorCriticImpl : public torch::nn::Module {
 public:
  // window: [B, T, F] normalised observations, oldest first, newest at T-1;
  // mask: [B, T], 1 for real steps. Models without memory read window[:, T-1].
  virtual PolicyOutput forward(const torch::Tensor& window, const torch::Tensor& mask) = 0;
  virtual const ModelSpec& spec() const = 0;
  // Observations per window the model reads (1: the newest only).
  virtual int64_t window_length() const { return 1; }

  // Paths that dynamic mode switching chooses between (empty: none).
  virtual std::vector<std::string> switchable_modes() const { return {}; }
  virtual std::string mode() const { return ""; }
  virtual void set_mode(const std::string& mode);  // throws std::invalid_argument
  // The generator that dropout draws from (never the global one).
  virtual void set_generator(const at::Generator& /*generator*/) {}

  // The action logits of forward(window, mask) alone, for callers that need
  // no value, attention or hidden state (greedy evaluation, mode
  // comparisons): a model may skip its critic here. Same logits, bit for bit.
  virtual torch::Tensor forward_logits(const torch::Tensor& window, const torch::Tensor& mask) {
    return forward(window, mask).logits;
  }
  // The logits and value of forward(window, mask) alone, for callers that need
  // no attention or hidden state (rollout collection, bootstrap values, value
  // traces, exac act): a model may skip the rest here. Same tensors, bit for bit.
  virtual PolicyValue forward_policy_value(const torch::Tensor& window, const torch::Tensor& mask) {
    auto out = forward(window, mask);
    return {out.logits, out.value};
  }
  // Forward through the named path whatever the current mode is.
  virtual PolicyOutput forward_mode(const torch::Tensor& window, const torch::Tensor& mask,
                                    const std::string& mode);
};

// Throws std::invalid_argument for an unknown kind (listing the known ones).
std::shared_ptr<ActorCriticImpl> make_model(const ModelSpec& spec);
std::vector<std::string> model_kinds();
// A new model of the same spec and mode with the same parameters and buffers.
std::shared_ptr<ActorCriticImpl> copy_model(ActorCriticImpl& model);

}  // namespace exac::models
