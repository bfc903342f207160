#pragma once
// eXActor-Critic models 1-4: GRU / BiGRU / Dual-Path encoders over an
// observation window, with temporal and feature attention for the actor and
// for the critic (eq. 13-18, 20). These are the reference modules, LibTorch
// ops written as the paper's equations; the fast executors built from them
// live in models/executors/ (docs/architecture.md, "The model").
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/modules/rnn.h>

#include <atomic>
#include <map>
#include <memory>
#include <vector>

#include "models/actor_critic.hpp"

namespace exac::models {

class FusedGru;    // models/executors/fused_gru.hpp
class FusedModel;  // models/executors/fused_model.hpp

// A GRU over a right-aligned window (padding at the front) in which padded
// steps never influence a real step's output: the forward direction runs on
// the window rotated so that real steps come first, the backward direction on
// the window reversed (newest first, padding last); outputs are put back in
// window order. Outputs at padded positions are meaningless and must be masked.
class WindowGRUImpl : public torch::nn::Module {
 public:
  // backend picks the executor, once: kFused runs exac's own GRU
  // (models/executors/fused_gru.hpp) wherever it applies, kReference LibTorch's.
  // Throws std::invalid_argument for kFused where exac was built without oneDNN.
  WindowGRUImpl(int64_t input, int64_t hidden, bool bidirectional, GruBackend backend = GruBackend::kReference);
  // x: [B, T, F], mask: [B, T] -> [B, T, H] or [B, T, 2H]
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& mask);
  // The same by LibTorch's GRU whatever the backend: the paper's equations.
  torch::Tensor forward_reference(const torch::Tensor& x, const torch::Tensor& mask);
  // One step of the forward direction: x [B, F], h [B, H] -> the next state [B, H].
  torch::Tensor step(const torch::Tensor& x, const torch::Tensor& h);
  // One step of the backward direction from a zero state (a BiGRU over a
  // window of one observation reads it so): x [B, F] -> [B, H].
  torch::Tensor step_backward(const torch::Tensor& x);
  // step() on host floats without tensors (acting on the fused backend):
  // x [rows, F], h [rows, H] -> dst [rows, H]. False (nothing written)
  // without the fused executor.
  bool step_host(const float* x, const float* h, int64_t rows, float* dst);
  // Carried memory over a segment: x [L, B, F] from h0 [B, H], the state
  // zeroed before step k of row b where keep[k][b] = 0, the state entering
  // step k detached where k is a positive multiple of bptt -> every step's
  // state [L, B, H]. The fused backend runs it as one hand GRU
  // (fused_carried_gru), the reference step by step.
  torch::Tensor sequence(const torch::Tensor& x, const torch::Tensor& h0, const torch::Tensor& keep,
                         int64_t bptt);
  int64_t calls() const { return calls_.load(); }  // forward passes so far (tests: selective activation)

 private:
  torch::nn::GRU forward_{nullptr}, backward_{nullptr};
  bool bidirectional_;
  std::shared_ptr<FusedGru> fused_;  // kFused's executor, or null
  std::atomic<int64_t> calls_{0};    // atomic: greedy evaluations act from several threads
};
TORCH_MODULE(WindowGRU);

// One head with its own attention: temporal attention alpha = softmax(W_a h_t)
// over real steps, context c = sum alpha_t h_t (eq. 17-18); feature attention
// beta = softmax(W_f c) over state variables, which gates the newest
// observation fed to the head beside c: z = [c, F * beta * s_T]. Its fused
// executors (without autograd, and with a hand backward) are in
// models/executors/fused_heads.hpp.
class AttentionHeadImpl : public torch::nn::Module {
 public:
  AttentionHeadImpl(int64_t hidden, int64_t features, int64_t out, double dropout);
  struct Output {
    torch::Tensor out;  // [B, out]
    Attention attention;
  };
  Output forward(const torch::Tensor& h, const torch::Tensor& mask, const torch::Tensor& newest);
  void set_generator(const at::Generator& g) { generator_ = g; }

  // What the executors read.
  const torch::nn::Linear& score() const { return score_; }      // W_a [1, H]
  const torch::nn::Linear& feature() const { return feature_; }  // W_f [F, H]
  const torch::nn::Linear& hidden() const { return hidden_; }    // [H, H + F]
  const torch::nn::Linear& out() const { return out_; }          // [out, H]
  double dropout() const { return dropout_; }
  int64_t features() const { return features_; }
  // Inverted dropout's keep mask [rows, cols] scaled by 1 / (1 - p), drawn
  // from the trainer's generator (saved in checkpoints).
  torch::Tensor dropout_keep(int64_t rows, int64_t cols);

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

// The paths a mode runs (kDual: bi then uni) and the weight of each in the
// heads' input (kDual: 0.5 each, eq. 20's average).
std::vector<PathMode> mode_paths(PathMode mode);
float path_weight(PathMode mode);
// The heads' outputs into a forward pass's result.
PolicyOutput with_heads(PolicyOutput out, const AttentionHeadImpl::Output& actor,
                        const AttentionHeadImpl::Output& critic);

class RecurrentActorCriticImpl : public ActorCriticImpl {
 public:
  // spec.gru_backend picks the executor, once: kFused builds a FusedModel
  // (models/executors/fused_model.hpp), which runs every call it applies to.
  explicit RecurrentActorCriticImpl(const ModelSpec& spec);
  PolicyOutput forward(const torch::Tensor& window, const torch::Tensor& mask) override;
  torch::Tensor forward_logits(const torch::Tensor& window, const torch::Tensor& mask) override;
  PolicyValue forward_policy_value(const torch::Tensor& window, const torch::Tensor& mask) override;
  PolicyOutput forward_mode(const torch::Tensor& window, const torch::Tensor& mask, PathMode mode) override;
  const ModelSpec& spec() const override { return spec_; }
  // Carried memory reads one observation per step.
  int64_t window_length() const override { return carried() ? 1 : spec_.window; }
  int64_t state_size() const override { return carried() ? spec_.hidden : 0; }
  CarriedStep forward_step(const torch::Tensor& obs, const torch::Tensor& state) override;
  CarriedStep forward_step_policy_value(const torch::Tensor& obs, const torch::Tensor& state) override;
  PolicyOutput forward_sequence_mode(const torch::Tensor& obs, const torch::Tensor& starts,
                                     const torch::Tensor& state, int64_t bptt, PathMode mode) override;
  PolicyOutput forward_sequence_last(const torch::Tensor& obs, const torch::Tensor& starts,
                                     const torch::Tensor& state) override;
  std::vector<PathMode> switchable_modes() const override;
  PathMode mode() const override { return spec_.mode; }
  void set_mode(PathMode mode) override;
  void set_generator(const at::Generator& g) override;
  std::string script_source(PathMode mode) const override;  // models/recurrent_script.cpp
  bool script_uses(const std::string& parameter, PathMode mode) const override;

  // What the executors read. Throws std::out_of_range for a path the model lacks.
  Path& path(PathMode name) { return paths_.at(name); }
  const WindowGRUImpl& path_encoder(PathMode name) const { return *paths_.at(name).gru; }
  AttentionHeadImpl& actor() { return *actor_; }
  AttentionHeadImpl& critic() { return *critic_; }
  // Throws c10::Error unless window is [B, T, F] and mask [B, T], or the
  // model has no path for mode.
  void check_inputs(const torch::Tensor& window, const torch::Tensor& mask, PathMode mode) const;

 private:
  bool carried() const { return spec_.memory == Memory::kCarried; }
  // Whether the fused executor runs a window call (carried models' calls go their own way).
  bool fused_infers(const torch::Tensor& window) const;
  // The heads on states h [R, H], each with its newest observation [R, F]
  // (carried memory: a sequence of one state per row).
  PolicyOutput carried_heads(const torch::Tensor& h, const torch::Tensor& newest);
  // Carried memory: what the heads read in `mode` at a step that took the
  // carried state from prev [R, H] (zero at an episode's start) to h [R, H]
  // on observations obs [R, F], and each path's part of it (PolicyOutput::
  // hidden). model1 and model2: h itself. model4: its uni path is h after
  // the LayerNorm; its bi path is the BiGRU over the window of one
  // observation, the forward direction starting from prev, the backward
  // from zero, then LayerNorm and projection; dual averages the two.
  struct CarriedRead {
    torch::Tensor heads;
    std::map<std::string, torch::Tensor> hidden;
  };
  CarriedRead carried_read(const torch::Tensor& prev, const torch::Tensor& h, const torch::Tensor& obs,
                           PathMode mode);
  // The carried read's heads, with its paths' states in out.hidden.
  PolicyOutput carried_output(const CarriedRead& read, const torch::Tensor& obs);
  void check_step_inputs(const torch::Tensor& obs, const torch::Tensor& state) const;
  void check_sequence_inputs(const torch::Tensor& obs, const torch::Tensor& starts,
                             const torch::Tensor& state, int64_t bptt) const;
  // The path's states for the heads; without project, before its projection.
  torch::Tensor run_path(PathMode name, const torch::Tensor& window, const torch::Tensor& mask, bool project = true);
  ModelSpec spec_;
  std::map<PathMode, Path> paths_;
  AttentionHead actor_{nullptr}, critic_{nullptr};
  std::shared_ptr<FusedModel> fused_;  // kFused's executor, or null
};

}  // namespace exac::models
