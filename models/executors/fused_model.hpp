#pragma once
// RecurrentActorCritic's executor where model.gru_backend = fused, built
// once with the module from its reference layers (models/recurrent.hpp):
// the same outputs as the reference forward, by exac's own GRU
// (fused_gru.hpp) and heads (fused_heads.hpp). docs/architecture.md, "The model".
#include <torch/types.h>

#include "models/recurrent.hpp"

namespace exac::models {

class FusedModel {
 public:
  // model: the module that owns this executor (it outlives it).
  explicit FusedModel(RecurrentActorCriticImpl& model) : model_(model) {}

  // Inference: no gradients, the model in eval mode, float on the CPU, no
  // autocast. Everything else runs the reference (or train() below).
  bool inference_applies(const torch::Tensor& window) const;
  // What infer() computes: the logits alone (greedy play), the logits and
  // the value (acting: the newest states' projection for PolicyOutput::hidden
  // is skipped), or everything forward() returns.
  enum class Outputs { kLogits, kPolicyValue, kAll };
  PolicyOutput infer(const torch::Tensor& window, const torch::Tensor& mask, PathMode mode,
                     Outputs outputs = Outputs::kAll);

  // Training and saliency: float on the CPU, no autocast; the hand GRU and
  // the heads' own backward.
  bool training_applies(const torch::Tensor& window) const;
  PolicyOutput train(const torch::Tensor& window, const torch::Tensor& mask, PathMode mode);

  // Carried memory's heads on states h [R, H], each with its newest
  // observation [R, F] (a sequence of one step per row): the inference heads
  // where inference_applies(h), else the training heads, the critic's on
  // critic_h (h's values, detached where the critic does not train the
  // memory). training_applies(h).
  PolicyOutput carried_heads(const torch::Tensor& h, const torch::Tensor& critic_h,
                             const torch::Tensor& newest);
  // The same heads' logits and value alone, without the attention weights:
  // the same values bit for bit. inference_applies(h).
  PolicyOutput carried_policy_value(const torch::Tensor& h, const torch::Tensor& newest);
  // The same on host floats: h [rows, H], newest [rows, F] -> logits
  // [rows, A], value [rows]; the same values bit for bit.
  void carried_policy_value_host(const float* h, const float* newest, int64_t rows, float* logits,
                                 float* value);

 private:
  // The path's states before its projection (the inference GRU, then LayerNorm in place).
  torch::Tensor path_states(PathMode name, const torch::Tensor& window, const torch::Tensor& mask);
  RecurrentActorCriticImpl& model_;
};

}  // namespace exac::models
