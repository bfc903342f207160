#pragma once
// A single-layer GRU over a right-aligned observation window (exactly
// PyTorch's GRU): without gradients, exac's own kernel on packed weights
// (models/executors/packed_gru.hpp); with gradients (training, saliency), a hand GRU
// on oneDNN's sgemm as one autograd function. The weights are the ordinary parameters of
// torch::nn::GRU modules (PyTorch's layout and gate order), so that Adam,
// checkpoints, replicas and exports see nothing new. docs/gru_kernels.md
// has the layouts, the mapping and the measurements.
#include <torch/nn/modules/rnn.h>
#include <torch/types.h>

#include <memory>
#include <string>
#include <vector>

#include "models/executors/kernels.hpp"  // onednn_available()

namespace exac::models {

// The four parameters of one direction, in PyTorch's layout:
// weight_ih [3H, F], weight_hh [3H, H], bias_ih [3H], bias_hh [3H], gates (r, z, n).
struct GruWeights {
  torch::Tensor weight_ih, weight_hh, bias_ih, bias_hh;
};

// One direction's weights repacked for the inference kernel (PackedGru),
// kept while the parameters are unchanged: their
// version counters and storage are the key, so an optimiser step or a
// checkpoint load repacks on the next call. Thread-safe.
class GruWeightCache {
 public:
  GruWeightCache();
  ~GruWeightCache();
  GruWeightCache(const GruWeightCache&) = delete;
  GruWeightCache& operator=(const GruWeightCache&) = delete;
  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// x: [B, T, F] float (CPU); lengths: real steps per row (padding at the
// front, as WindowGRU's windows). The forward direction reads each row
// rotated so that its real steps come first, the backward direction reads it
// newest first; outputs are put back in window order: [B, T, H] or [B, T, 2H]
// (forward then backward). Outputs at padded positions are meaningless.
// Differentiable in x and in every weight when grad mode is on (the hand
// GRU); otherwise it runs the inference kernel, on at::get_num_threads()
// threads for large batches. Throws std::runtime_error when oneDNN is not
// available. caches: one per direction (or nullptr: repack every call).
torch::Tensor fused_window_gru(const torch::Tensor& x, const std::vector<int64_t>& lengths,
                                const GruWeights& forward, const GruWeights* backward,
                                GruWeightCache* caches = nullptr);

// Carried memory (docs/memory.md): the GRU over a rollout segment x
// [L, B, F] (time-major) from the state h0 [B, H], the state zeroed before
// step k of row b where keep[k][b] = 0 (an episode's start; keep undefined:
// no resets), and with
// gradients truncated every bptt steps (the state entering step k, k a
// positive multiple of bptt, is detached): RecurrentActorCriticImpl::
// forward_sequence's reference recurrence. Returns every step's state
// [L, B, H]. Differentiable in x, h0 and every weight when grad mode is on
// (the hand GRU); otherwise the inference kernel. Throws std::runtime_error
// when oneDNN is not available.
torch::Tensor fused_carried_gru(const torch::Tensor& x, const torch::Tensor& h0, const torch::Tensor& keep,
                                int64_t bptt, const GruWeights& w, GruWeightCache* cache = nullptr);

// WindowGRU's executor where model.gru_backend = fused, built once with the
// module: the window's lengths from its mask, the weights from its LibTorch
// GRUs, one weight cache per direction, then fused_window_gru.
class FusedGru {
 public:
  FusedGru();  // throws std::invalid_argument where exac was built without oneDNN
  // The calls it runs (the CPU's); WindowGRU runs LibTorch's GRU for the rest.
  bool applies(const torch::Tensor& x) const { return x.device().is_cpu(); }
  // x: [B, T, F], mask: [B, T]; backward: nullptr for a unidirectional GRU.
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& mask, torch::nn::GRU& forward,
                        torch::nn::GRU* backward);
  // fused_carried_gru with gru's weights and the cache of `direction` (0
  // forward, 1 backward: model4's bi path steps both from a carried state).
  torch::Tensor carried(const torch::Tensor& x, const torch::Tensor& h0, const torch::Tensor& keep,
                        int64_t bptt, torch::nn::GRU& gru, int direction = 0);
  // One carried step on host floats, without tensors or autograd (acting):
  // x [rows, F], h0 [rows, H] -> dst [rows, H] (not aliasing h0), by the
  // inference kernel with gru's weights (the forward direction's cache):
  // fused_carried_gru's values, bit for bit.
  void step_host(const float* x, const float* h0, int64_t rows, float* dst, torch::nn::GRU& gru);

 private:
  GruWeightCache caches_[2];
};

}  // namespace exac::models
