#pragma once
// eXActor-Critic models 1-4: GRU / BiGRU / Dual-Path encoders over an
// observation window, with temporal and feature attention for the actor and
// for the critic (eq. 13-18, 20).
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/modules/rnn.h>

#include <atomic>

#include "models/actor_critic.hpp"
#include "models/onednn_gru.hpp"

namespace exac::models {

// A GRU over a right-aligned window (padding at the front) in which padded
// steps never influence a real step's output: the forward direction runs on
// the window rotated so that real steps come first, the backward direction on
// the window reversed (newest first, padding last); outputs are put back in
// window order. Outputs at padded positions are meaningless and must be masked.
class WindowGRUImpl : public torch::nn::Module {
 public:
  // Throws std::invalid_argument for kFused where exac was built without oneDNN.
  WindowGRUImpl(int64_t input, int64_t hidden, bool bidirectional, GruBackend backend = GruBackend::kReference);
  // x: [B, T, F], mask: [B, T] -> [B, T, H] or [B, T, 2H]
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& mask);
  int64_t calls() const { return calls_.load(); }  // forward passes so far (tests: selective activation)

 private:
  torch::Tensor forward_torch(const torch::Tensor& x, const torch::Tensor& mask);
  torch::nn::GRU forward_{nullptr}, backward_{nullptr};
  bool bidirectional_;
  bool onednn_ = false;
  std::shared_ptr<GruWeightCache[]> caches_;  // onednn: one per direction
  std::atomic<int64_t> calls_{0};  // atomic: greedy evaluations act from several threads
};
TORCH_MODULE(WindowGRU);

// One head with its own attention: temporal attention alpha = softmax(W_a h_t)
// over real steps, context c = sum alpha_t h_t (eq. 17-18); feature attention
// beta = softmax(W_f c) over state variables, which gates the newest
// observation fed to the head beside c: z = [c, F * beta * s_T].
class AttentionHeadImpl : public torch::nn::Module {
 public:
  AttentionHeadImpl(int64_t hidden, int64_t features, int64_t out, double dropout);
  struct Output {
    torch::Tensor out;  // [B, out]
    Attention attention;
  };
  Output forward(const torch::Tensor& h, const torch::Tensor& mask, const torch::Tensor& newest);
  // The same without autograd or dropout, in plain loops and Eigen instead of
  // a few dozen small LibTorch ops (acting; docs/gru_kernels.md). The head's
  // input h_t is a weighted sum of parts, each a path's states S_t [W] and,
  // for a projected path, its Linear: h_t = sum_p weight_p (P_p S_t + b_p).
  // The projection is folded into the attention instead of applied to all T
  // steps: scores use P^T w_a, the context is P (sum_t alpha_t S_t) + b_p.
  struct Part {
    const float* states;                 // [B, T, W]
    int64_t width;                       // W
    const torch::nn::Linear* project;    // nullptr: h_t = S_t
    float weight;
  };
  // mask: B*T floats; window: [B, T, F] floats.
  Output forward_inference(const std::vector<Part>& parts, int64_t b, int64_t t, const float* mask,
                           const float* window);
  // The training forward over the same parts (LibTorch tensors this time),
  // by hand: one autograd function for the whole head, differentiable in
  // every part's states, in the parts' projections, in the head's parameters
  // and in newest (models/attention_train.cpp). Dropout draws as forward().
  // Float CPU tensors only (the onednn backend's path; torch keeps forward()).
  struct TrainPart {
    torch::Tensor states;               // [B, T, W]
    const torch::nn::Linear* project;   // nullptr: h_t = S_t
    double weight;
  };
  Output forward_parts(const std::vector<TrainPart>& parts, const torch::Tensor& mask, const torch::Tensor& newest);
  void set_generator(const at::Generator& g) { generator_ = g; }

 private:
  torch::nn::Linear score_{nullptr}, feature_{nullptr}, hidden_{nullptr}, out_{nullptr};
  double dropout_;
  int64_t features_;
  c10::optional<at::Generator> generator_;
};
TORCH_MODULE(AttentionHead);

// A path: encoder, then optional LayerNorm and projection to the heads' width.
struct Path {
  WindowGRU gru{nullptr};
  torch::nn::LayerNorm norm{nullptr};
  torch::nn::Linear project{nullptr};
};

class RecurrentActorCriticImpl : public ActorCriticImpl {
 public:
  explicit RecurrentActorCriticImpl(const ModelSpec& spec);
  PolicyOutput forward(const torch::Tensor& window, const torch::Tensor& mask) override;
  torch::Tensor forward_logits(const torch::Tensor& window, const torch::Tensor& mask) override;
  PolicyValue forward_policy_value(const torch::Tensor& window, const torch::Tensor& mask) override;
  PolicyOutput forward_mode(const torch::Tensor& window, const torch::Tensor& mask,
                            const std::string& mode) override;
  const ModelSpec& spec() const override { return spec_; }
  int64_t window_length() const override { return spec_.window; }
  std::vector<std::string> switchable_modes() const override;
  std::string mode() const override { return spec_.mode; }
  void set_mode(const std::string& mode) override;
  void set_generator(const at::Generator& g) override;
  const WindowGRUImpl& path_encoder(const std::string& name) const { return *paths_.at(name).gru; }

 private:
  // Throws c10::Error unless window is [B, T, F] and mask [B, T].
  void check_inputs(const torch::Tensor& window, const torch::Tensor& mask) const;
  // The path's states for the heads; without project, before its projection.
  torch::Tensor run_path(const std::string& name, const torch::Tensor& window, const torch::Tensor& mask,
                         bool project = true);
  // model.gru_backend = onednn with gradients, float on the CPU, no autocast:
  // the heads' own backward (AttentionHeadImpl::forward_parts).
  bool fused_training(const torch::Tensor& window) const;
  PolicyOutput forward_training(const torch::Tensor& window, const torch::Tensor& mask, const std::string& mode);
  // model.gru_backend = onednn without gradients: the fused inference path.
  bool fused_inference(const torch::Tensor& window) const;
  // The path's states before its projection (the inference GRU, then LayerNorm in place).
  torch::Tensor run_path_inference(const std::string& name, const torch::Tensor& window, const torch::Tensor& mask);
  // What the fused path computes: the logits alone (greedy play), the logits
  // and the value (acting: the newest states' projection for
  // PolicyOutput::hidden is skipped), or everything forward() returns.
  enum class Outputs { logits, policy_value, all };
  PolicyOutput forward_fused(const torch::Tensor& window, const torch::Tensor& mask, const std::string& mode,
                             Outputs outputs = Outputs::all);
  ModelSpec spec_;
  std::map<std::string, Path> paths_;
  AttentionHead actor_{nullptr}, critic_{nullptr};
};

}  // namespace exac::models
