#pragma once
// The attention heads' executors (models/recurrent.hpp, AttentionHeadImpl):
// the same outputs as AttentionHeadImpl::forward, computed without a few
// dozen small LibTorch ops. The head's input h_t is a weighted sum of parts,
// each a path's states S_t [W] and, for a projected path, its Linear:
// h_t = sum_p weight_p (P_p S_t + b_p). The projection is folded into the
// attention instead of applied to all T steps: scores use P^T w_a, the
// context is P (sum_t alpha_t S_t) + b_p (docs/gru_kernels.md).
#include <torch/nn/modules/linear.h>

#include <vector>

#include "models/recurrent.hpp"

namespace exac::models {

// Without autograd or dropout, in plain loops and Eigen (acting).
struct HeadPart {
  const float* states;               // [B, T, W]
  int64_t width;                     // W
  const torch::nn::Linear* project;  // nullptr: h_t = S_t
  float weight;
};
// mask: B*T floats; window: [B, T, F] floats.
AttentionHeadImpl::Output head_inference(const AttentionHeadImpl& head, const std::vector<HeadPart>& parts,
                                         int64_t b, int64_t t, const float* mask, const float* window);

// The head on a sequence of one step per row (carried memory), its output
// alone: with one step the temporal attention is 1 and the context is the
// state, so this is head_inference's output bit for bit with t = 1, one
// part and no projection, without the attention tensors or allocations
// (buffers per thread). h: [b, width]; newest: [b, F]; out: [b, out].
void head_step_inference(const AttentionHeadImpl& head, const float* h, int64_t b, int64_t width,
                         const float* newest, float* out);

// The training forward over the same parts (LibTorch tensors this time), by
// hand: one autograd function for the whole head, differentiable in every
// part's states, in the parts' projections, in the head's parameters and in
// newest (models/executors/head_training.cpp). Dropout draws as
// AttentionHeadImpl::forward does. Float CPU tensors only.
struct HeadTrainPart {
  torch::Tensor states;              // [B, T, W]
  const torch::nn::Linear* project;  // nullptr: h_t = S_t
  double weight;
};
AttentionHeadImpl::Output head_training(AttentionHeadImpl& head, const std::vector<HeadTrainPart>& parts,
                                        const torch::Tensor& mask, const torch::Tensor& newest);

}  // namespace exac::models
