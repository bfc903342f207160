#pragma once
// The interface every exac policy implements, and the model factory.
#include <ATen/core/Generator.h>
#include <torch/nn/module.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "models/model_spec.hpp"

namespace exac::models {

// Attention weights of one head (actor or critic).
struct Attention {
  torch::Tensor temporal;  // [B, T] softmax over real window steps (0 on padding), eq. 17
  torch::Tensor feature;   // [B, F] softmax over state variables
};

// What a forward pass returns; fields are named, never positional.
struct PolicyOutput {
  // [B, A] the actor's outputs: unnormalised action log-probabilities, or
  // (ModelSpec::continuous) the mean of each action value.
  torch::Tensor logits;
  torch::Tensor value;                          // [B] state-value estimate V(s)
  Attention actor_attention, critic_attention;  // undefined tensors for the baseline
  // path name -> [B, H] the state of each path that ran at the newest step
  // (after its LayerNorm and projection: what the heads read there).
  std::map<std::string, torch::Tensor> hidden;
};

// What acting needs of a forward pass: the policy and the critic.
struct PolicyValue {
  torch::Tensor logits;  // [B, A] as PolicyOutput::logits
  torch::Tensor value;   // [B]
};

// One step of carried memory: the output and the state to carry to the next step.
struct CarriedStep {
  PolicyOutput out;
  torch::Tensor state;  // [B, S]
};

class ActorCriticImpl : public torch::nn::Module {
 public:
  // window: [B, T, F] normalised observations, oldest first, newest at T-1;
  // mask: [B, T], 1 for real steps. Models without memory read window[:, T-1].
  virtual PolicyOutput forward(const torch::Tensor& window, const torch::Tensor& mask) = 0;
  virtual const ModelSpec& spec() const = 0;
  // Continuous actions: the parameter log_std [A], the Gaussian's log
  // standard deviations for every state; undefined for discrete actions.
  const torch::Tensor& log_std() const { return log_std_; }
  // Observations per window the model reads (1: the newest only).
  virtual int64_t window_length() const { return 1; }

  // Paths that dynamic mode switching chooses between (empty: none).
  virtual std::vector<PathMode> switchable_modes() const { return {}; }
  // The path(s) that forward() runs (kNone: a model without paths).
  virtual PathMode mode() const { return PathMode::kNone; }
  virtual void set_mode(PathMode mode);  // throws std::invalid_argument for a mode the model lacks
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
  // The model's TorchScript source, kept beside its reference code
  // (models/*_script.cpp) for src/deploy's export: a method
  //   policy(self, x: Tensor, mask: Tensor) -> Tuple[logits, value, temporal, feature]
  // over normalised float windows (attention: empty tensors where the model
  // has none), in `mode`, reading the parameters script_uses() keeps as
  // attributes named as named_parameters() with '.' replaced by '_'.
  virtual std::string script_source(PathMode mode) const = 0;
  virtual bool script_uses(const std::string& /*parameter*/, PathMode /*mode*/) const { return true; }
  // Forward through the named path whatever the current mode is.
  virtual PolicyOutput forward_mode(const torch::Tensor& window, const torch::Tensor& mask,
                                    PathMode mode);

  // Carried memory (ModelSpec::memory == kCarried, docs/memory.md): the width
  // of the state each environment carries from step to step, zero at an
  // episode's start; 0 for a model that carries none. Such a model's
  // forward(window, mask) reads the window from a zero state (a window of
  // one observation: its episode's first step).
  virtual int64_t state_size() const { return 0; }
  // One step: obs [B, F] normalised, state [B, S] -> the output and the next
  // state. Throws std::logic_error for a model that carries none.
  virtual CarriedStep forward_step(const torch::Tensor& obs, const torch::Tensor& state);
  // forward_step's logits, value and state alone (rollout collection, greedy
  // play, exac act): out.logits, out.value and state are set, the attention
  // weights and out.hidden are not, which the fused path then skips.
  virtual CarriedStep forward_step_policy_value(const torch::Tensor& obs, const torch::Tensor& state) {
    return forward_step(obs, state);
  }
  // A rollout segment, time-major: obs [L, B, F], starts [L, B] (1 where an
  // episode begins: the state is zeroed before that step), state [B, S] at
  // the segment's start; the outputs of rows l * B + i. Gradients flow back
  // through at most `bptt` steps (the state is detached every bptt steps).
  PolicyOutput forward_sequence(const torch::Tensor& obs, const torch::Tensor& starts,
                                const torch::Tensor& state, int64_t bptt) {
    return forward_sequence_mode(obs, starts, state, bptt, mode());
  }
  // The same through the named path(s) whatever the current mode is (model4's
  // inactive path learns from the active path's segments). Throws
  // std::logic_error for a model that carries no state.
  virtual PolicyOutput forward_sequence_mode(const torch::Tensor& obs, const torch::Tensor& starts,
                                             const torch::Tensor& state, int64_t bptt, PathMode mode);
  // forward_sequence's output at the segment's last step alone (B rows),
  // through time over the whole segment: explain's saliency over a horizon,
  // which reads no other step's heads. The same values as those rows of
  // forward_sequence(obs, starts, state, L), to float rounding.
  virtual PolicyOutput forward_sequence_last(const torch::Tensor& obs, const torch::Tensor& starts,
                                             const torch::Tensor& state);

 protected:
  // Registers log_std for a continuous spec (after the model's own modules,
  // so that a discrete model's parameters are as they were); a no-op otherwise.
  void register_action_parameters(const ModelSpec& spec);

 private:
  torch::Tensor log_std_;
};

std::shared_ptr<ActorCriticImpl> make_model(const ModelSpec& spec);
// A new model of the same spec and mode with the same parameters and buffers.
std::shared_ptr<ActorCriticImpl> copy_model(ActorCriticImpl& model);

}  // namespace exac::models
