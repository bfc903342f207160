#include "models/recurrent.hpp"

#include "models/kernels.hpp"
#include "models/onednn_gru.hpp"

#include <ATen/autocast_mode.h>
#include <torch/nn/init.h>
#include <torch/torch.h>

#include <Eigen/Core>
#include <algorithm>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace exac::models {
namespace {

torch::nn::Linear orthogonal_linear(int64_t in, int64_t out, double gain) {
  torch::nn::Linear l(in, out);
  torch::NoGradGuard no_grad;
  torch::nn::init::orthogonal_(l->weight, gain);
  torch::nn::init::zeros_(l->bias);
  return l;
}

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstMap = Eigen::Map<const RowMatrix>;
using MutableMap = Eigen::Map<RowMatrix>;

// out[rows, n] = x[rows, in] * W^T + b for a Linear's weight [n, in] and bias [n].
void linear(const ConstMap& x, const torch::nn::Linear& l, MutableMap out) {
  const ConstMap w(l->weight.data_ptr<float>(), l->weight.size(0), l->weight.size(1));
  const Eigen::Map<const Eigen::RowVectorXf> b(l->bias.data_ptr<float>(), l->bias.size(0));
  out.noalias() = x * w.transpose();
  out.rowwise() += b;
}

// The paths a mode runs (dual: both) and the weight of each in the heads' input.
std::vector<std::string> mode_paths(const std::string& mode) {
  return mode == "dual" ? std::vector<std::string>{"bi", "uni"} : std::vector<std::string>{mode};
}
float path_weight(const std::string& mode) { return mode == "dual" ? 0.5f : 1.0f; }

// The heads' outputs into a forward pass's result.
PolicyOutput with_heads(PolicyOutput out, const AttentionHeadImpl::Output& actor,
                        const AttentionHeadImpl::Output& critic) {
  out.logits = actor.out;
  out.value = critic.out.squeeze(-1);
  out.actor_attention = actor.attention;
  out.critic_attention = critic.attention;
  return out;
}

}  // namespace

// models/kernels.hpp
const char* kernels_target() {
#ifdef EXAC_NATIVE_KERNELS
  return "native";
#else
  return "portable";
#endif
}

void masked_softmax(float* v, const float* mask, int64_t n) {
  float top = -std::numeric_limits<float>::infinity();
  for (int64_t i = 0; i < n; ++i)
    if (!mask || mask[i] > 0) top = std::max(top, v[i]);
  float sum = 0;
  for (int64_t i = 0; i < n; ++i) {
    v[i] = (!mask || mask[i] > 0) ? std::exp(v[i] - top) : 0.0f;
    sum += v[i];
  }
  for (int64_t i = 0; i < n; ++i) v[i] /= sum;
}

WindowGRUImpl::WindowGRUImpl(int64_t input, int64_t hidden, bool bidirectional, GruBackend backend)
    : bidirectional_(bidirectional), onednn_(backend == GruBackend::kFused) {
  if (onednn_ && !onednn_available())
    throw std::invalid_argument("model.gru_backend = fused: this exac was built without oneDNN");
  if (onednn_) caches_.reset(new GruWeightCache[2]);
  forward_ =
      register_module("forward", torch::nn::GRU(torch::nn::GRUOptions(input, hidden).batch_first(true)));
  if (bidirectional)
    backward_ =
        register_module("backward", torch::nn::GRU(torch::nn::GRUOptions(input, hidden).batch_first(true)));
}

torch::Tensor WindowGRUImpl::forward(const torch::Tensor& x, const torch::Tensor& mask) {
  TORCH_CHECK(x.dim() == 3, "expected window [B, T, F], got ", x.sizes());
  TORCH_CHECK(mask.dim() == 2 && mask.size(0) == x.size(0) && mask.size(1) == x.size(1),
              "expected mask [B, T] matching the window, got ", mask.sizes());
  ++calls_;
  if (!onednn_ || !x.device().is_cpu()) return forward_torch(x, mask);
  // Real steps per row (the mask is 1 on them, padding at the front).
  const torch::Tensor m = mask.to(torch::kFloat).contiguous();
  const float* mp = m.data_ptr<float>();
  const int64_t b = x.size(0), t = x.size(1);
  std::vector<int64_t> lengths(static_cast<size_t>(b));
  for (int64_t i = 0; i < b; ++i) {
    int64_t n = 0;
    for (int64_t j = 0; j < t; ++j) n += mp[i * t + j] > 0.5f;
    lengths[static_cast<size_t>(i)] = n;
  }
  auto weights = [](torch::nn::GRU& gru) {
    const auto w = gru->all_weights();  // weight_ih, weight_hh, bias_ih, bias_hh
    return GruWeights{w[0], w[1], w[2], w[3]};
  };
  const GruWeights f = weights(forward_);
  if (!bidirectional_) return onednn_window_gru(x, lengths, f, nullptr, caches_.get());
  const GruWeights bw = weights(backward_);
  return onednn_window_gru(x, lengths, f, &bw, caches_.get());
}

torch::Tensor WindowGRUImpl::forward_torch(const torch::Tensor& x, const torch::Tensor& mask) {
  const int64_t b = x.size(0), t = x.size(1);
  const torch::Tensor length = mask.sum(1).to(torch::kLong);  // real steps per row
  const bool full = length.min().item<int64_t>() == t;
  torch::Tensor out;
  if (full) {
    out = std::get<0>(forward_->forward(x));
  } else {
    // Rotate each row left by its padding so that real steps come first.
    const torch::Tensor shift = (t - length).unsqueeze(1);                        // [B, 1]
    const torch::Tensor steps = torch::arange(t, length.options()).unsqueeze(0);  // [1, T]
    const torch::Tensor to_left = (steps + shift).remainder(t);                   // [B, T]
    const torch::Tensor to_right = (steps - shift + t).remainder(t);
    const torch::Tensor left = x.gather(1, to_left.unsqueeze(-1).expand({b, t, x.size(2)}));
    const torch::Tensor out_left = std::get<0>(forward_->forward(left));
    out = out_left.gather(1, to_right.unsqueeze(-1).expand({b, t, out_left.size(2)}));
  }
  if (!bidirectional_) return out;
  // Reversed, the window is newest first with its padding last: the backward
  // state at step t summarises x_t .. x_{T-1}, real steps only (eq. 20).
  const torch::Tensor back = std::get<0>(backward_->forward(x.flip(1))).flip(1);
  return torch::cat({out, back}, -1);
}

AttentionHeadImpl::AttentionHeadImpl(int64_t hidden, int64_t features, int64_t out, double dropout)
    : dropout_(dropout), features_(features) {
  score_ = register_module("score", orthogonal_linear(hidden, 1, 1.0));
  feature_ = register_module("feature", orthogonal_linear(hidden, features, 1.0));
  hidden_ = register_module("hidden", orthogonal_linear(hidden + features, hidden, std::sqrt(2.0)));
  out_ = register_module("out", orthogonal_linear(hidden, out, out == 1 ? 1.0 : 0.01));
}

AttentionHeadImpl::Output AttentionHeadImpl::forward(const torch::Tensor& h, const torch::Tensor& mask,
                                                     const torch::Tensor& newest) {
  // eq. 17: alpha_t = softmax(W_a h_t) over real steps only.
  const torch::Tensor scores = score_->forward(h)
                                   .squeeze(-1)
                                   .to(torch::kFloat)
                                   .masked_fill(mask <= 0, -std::numeric_limits<float>::infinity());
  const torch::Tensor alpha = torch::softmax(scores, 1);                 // [B, T]
  torch::Tensor c = (alpha.unsqueeze(-1) * h.to(torch::kFloat)).sum(1);  // eq. 18: [B, H]
  if (is_training() && dropout_ > 0) {
    // Inverted dropout drawing from the trainer's generator (saved in checkpoints).
    const torch::Tensor keep = torch::bernoulli(torch::full_like(c, 1.0 - dropout_), generator_);
    c = c * keep / (1.0 - dropout_);
  }
  const torch::Tensor beta = torch::softmax(feature_->forward(c).to(torch::kFloat), -1);  // [B, F]
  const torch::Tensor z = torch::cat({c, static_cast<double>(features_) * beta * newest}, -1);
  const torch::Tensor out = out_->forward(torch::tanh(hidden_->forward(z))).to(torch::kFloat);
  return {out, {alpha, beta}};
}

AttentionHeadImpl::Output AttentionHeadImpl::forward_inference(const std::vector<Part>& parts, int64_t b,
                                                               int64_t t, const float* mask, const float* window) {
  const int64_t w = score_->weight.size(1), f = features_;
  const Eigen::Map<const Eigen::VectorXf> score_w(score_->weight.data_ptr<float>(), w);
  torch::Tensor alpha = torch::empty({b, t}), beta = torch::empty({b, f});
  MutableMap a(alpha.data_ptr<float>(), b * t, 1);
  a.setConstant(score_->bias.data_ptr<float>()[0]);
  // eq. 17: scores w_a . h_t + b_a, part by part.
  for (const auto& p : parts) {
    const ConstMap states(p.states, b * t, p.width);
    if (p.project) {
      const auto& l = *p.project;
      const ConstMap pw(l->weight.data_ptr<float>(), w, p.width);
      const Eigen::Map<const Eigen::VectorXf> pb(l->bias.data_ptr<float>(), w);
      const Eigen::VectorXf folded = pw.transpose() * score_w;
      a.noalias() += p.weight * (states * folded);
      a.array() += p.weight * pb.dot(score_w);
    } else {
      a.noalias() += p.weight * (states * score_w);
    }
  }
  for (int64_t i = 0; i < b; ++i) masked_softmax(alpha.data_ptr<float>() + i * t, mask + i * t, t);
  // eq. 18: c = sum_t alpha_t h_t, part by part.
  RowMatrix c = RowMatrix::Zero(b, w);
  for (const auto& p : parts) {
    const ConstMap states(p.states, b * t, p.width);
    RowMatrix pooled(b, p.width);
    for (int64_t i = 0; i < b; ++i)
      pooled.row(i).noalias() = a.block(i * t, 0, t, 1).transpose() * states.block(i * t, 0, t, p.width);
    if (p.project) {
      RowMatrix projected(b, w);
      linear(ConstMap(pooled.data(), b, p.width), *p.project, MutableMap(projected.data(), b, w));
      c += p.weight * projected;
    } else {
      c += p.weight * pooled;
    }
  }
  MutableMap bt(beta.data_ptr<float>(), b, f);
  linear(ConstMap(c.data(), b, w), feature_, bt);
  RowMatrix z(b, w + f);
  z.leftCols(w) = c;
  for (int64_t i = 0; i < b; ++i) {
    masked_softmax(beta.data_ptr<float>() + i * f, nullptr, f);
    const float* newest = window + (i * t + t - 1) * f;
    for (int64_t j = 0; j < f; ++j) z(i, w + j) = static_cast<float>(f) * bt(i, j) * newest[j];
  }
  RowMatrix hidden(b, hidden_->weight.size(0));
  linear(ConstMap(z.data(), b, w + f), hidden_, MutableMap(hidden.data(), hidden.rows(), hidden.cols()));
  hidden = hidden.array().tanh().matrix();
  torch::Tensor out = torch::empty({b, out_->weight.size(0)});
  linear(ConstMap(hidden.data(), hidden.rows(), hidden.cols()), out_, MutableMap(out.data_ptr<float>(), b, out.size(1)));
  return {out, {alpha, beta}};
}

RecurrentActorCriticImpl::RecurrentActorCriticImpl(const ModelSpec& spec) : spec_(spec) {
  const int64_t f = spec.observation_size, h = spec.hidden;
  if (spec.window < 1)
    throw std::invalid_argument("model.window must be >= 1, got " + std::to_string(spec.window));
  auto add = [&](const std::string& name, bool bi, bool norm, bool project) {
    Path p;
    p.gru = register_module(name + "_gru", WindowGRU(f, h, bi, spec.gru_backend));
    const int64_t width = bi ? 2 * h : h;
    if (norm)
      p.norm = register_module(name + "_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({width})));
    if (project) p.project = register_module(name + "_project", orthogonal_linear(width, h, 1.0));
    paths_[name] = p;
  };
  int64_t head_width = h;
  if (spec.kind == "model1" || spec.kind == "model2") {
    add("uni", false, false, false);
    spec_.mode = "uni";
  } else if (spec.kind == "model3") {
    add("bi", true, false, false);
    head_width = 2 * h;
    spec_.mode = "bi";
  } else if (spec.kind == "model4") {
    add("bi", true, true, true);  // BiGRU -> LayerNorm(2H) -> H, so that the heads are shared
    add("uni", false, true, false);
    if (spec.mode != "bi" && spec.mode != "uni" && spec.mode != "dual")
      throw std::invalid_argument("model.mode must be bi, uni or dual, got '" + spec.mode + "'");
  } else {
    throw std::invalid_argument("RecurrentActorCritic: unknown kind '" + spec.kind + "'");
  }
  actor_ = register_module("actor", AttentionHead(head_width, f, spec.num_actions, spec.dropout));
  critic_ = register_module("critic", AttentionHead(head_width, f, 1, spec.dropout));
}

std::vector<std::string> RecurrentActorCriticImpl::switchable_modes() const {
  if (spec_.kind == "model4") return {"bi", "uni"};
  return {};
}

void RecurrentActorCriticImpl::set_mode(const std::string& mode) {
  const bool ok =
      spec_.kind == "model4" ? (mode == "bi" || mode == "uni" || mode == "dual") : mode == spec_.mode;
  if (!ok) throw std::invalid_argument("model " + spec_.kind + " has no mode '" + mode + "'");
  spec_.mode = mode;
}

void RecurrentActorCriticImpl::set_generator(const at::Generator& g) {
  actor_->set_generator(g);
  critic_->set_generator(g);
}

torch::Tensor RecurrentActorCriticImpl::run_path(const std::string& name, const torch::Tensor& window,
                                                 const torch::Tensor& mask, bool project) {
  Path& p = paths_.at(name);
  torch::Tensor h = p.gru->forward(window, mask);
  if (p.norm) h = p.norm->forward(h);
  if (project && p.project) h = p.project->forward(h);
  return h;
}

bool RecurrentActorCriticImpl::fused_training(const torch::Tensor& window) const {
  return spec_.gru_backend == GruBackend::kFused && window.device().is_cpu() &&
         window.scalar_type() == torch::kFloat && !at::autocast::is_cpu_enabled();
}

PolicyOutput RecurrentActorCriticImpl::forward_training(const torch::Tensor& window, const torch::Tensor& mask,
                                                        const std::string& mode) {
  TORCH_CHECK(mode == "dual" || paths_.count(mode) > 0, "model ", spec_.kind, " has no path '", mode, "'");
  const int64_t newest_step = window.size(1) - 1;
  PolicyOutput out;
  std::vector<AttentionHeadImpl::TrainPart> parts;
  for (const auto& name : mode_paths(mode)) {
    const torch::Tensor s = run_path(name, window, mask, /*project=*/false);
    Path& p = paths_.at(name);
    parts.push_back({s, p.project ? &p.project : nullptr, path_weight(mode)});
    const torch::Tensor newest = s.select(1, newest_step);
    out.hidden[name] = p.project ? p.project->forward(newest) : newest;
  }
  const torch::Tensor newest = window.select(1, newest_step);
  auto actor = actor_->forward_parts(parts, mask, newest);
  auto critic = critic_->forward_parts(parts, mask, newest);
  return with_heads(std::move(out), actor, critic);
}

bool RecurrentActorCriticImpl::fused_inference(const torch::Tensor& window) const {
  return spec_.gru_backend == GruBackend::kFused && !torch::GradMode::is_enabled() && !is_training() &&
         window.device().is_cpu() && window.scalar_type() == torch::kFloat && !at::autocast::is_cpu_enabled();
}

torch::Tensor RecurrentActorCriticImpl::run_path_inference(const std::string& name, const torch::Tensor& window,
                                                           const torch::Tensor& mask) {
  Path& p = paths_.at(name);
  torch::Tensor h = p.gru->forward(window, mask).contiguous();  // the inference kernel (models/packed_gru.hpp)
  const int64_t rows = h.size(0) * h.size(1), width = h.size(2);
  if (p.norm) {
    // LayerNorm over the last dimension, in place (h is this call's own buffer).
    MutableMap x(h.data_ptr<float>(), rows, width);
    const Eigen::Map<const Eigen::ArrayXf> gamma(p.norm->weight.data_ptr<float>(), width);
    const Eigen::Map<const Eigen::ArrayXf> beta(p.norm->bias.data_ptr<float>(), width);
    const float eps = static_cast<float>(p.norm->options.eps());
    for (int64_t r = 0; r < rows; ++r) {
      auto row = x.row(r).array();
      row -= row.mean();
      row *= 1.0f / std::sqrt(row.square().mean() + eps);
      row = row * gamma.transpose() + beta.transpose();
    }
  }
  return h;
}

PolicyOutput RecurrentActorCriticImpl::forward_fused(const torch::Tensor& window_in, const torch::Tensor& mask_in,
                                                     const std::string& mode, Outputs outputs) {
  TORCH_CHECK(mode == "dual" || paths_.count(mode) > 0, "model ", spec_.kind, " has no path '", mode, "'");
  const torch::Tensor window = window_in.contiguous();
  const torch::Tensor mask = mask_in.to(torch::kFloat).contiguous();
  const int64_t b = window.size(0), t = window.size(1);
  const float weight = path_weight(mode);
  std::vector<torch::Tensor> states;
  std::vector<AttentionHeadImpl::Part> parts;
  PolicyOutput out;
  for (const auto& name : mode_paths(mode)) {
    states.push_back(run_path_inference(name, window, mask));
    const torch::Tensor& s = states.back();
    const Path& p = paths_.at(name);
    parts.push_back({s.data_ptr<float>(), s.size(2), p.project ? &p.project : nullptr, weight});
    if (outputs != Outputs::all) continue;
    // The newest step's state, projected (what PolicyOutput::hidden holds).
    const torch::Tensor newest = s.select(1, t - 1).contiguous();
    if (p.project) {
      torch::Tensor h = torch::empty({b, p.project->weight.size(0)});
      linear(ConstMap(newest.data_ptr<float>(), b, s.size(2)), p.project, MutableMap(h.data_ptr<float>(), b, h.size(1)));
      out.hidden[name] = h;
    } else {
      out.hidden[name] = newest;
    }
  }
  auto actor = actor_->forward_inference(parts, b, t, mask.data_ptr<float>(), window.data_ptr<float>());
  out.logits = actor.out;
  if (outputs == Outputs::logits) return out;
  auto critic = critic_->forward_inference(parts, b, t, mask.data_ptr<float>(), window.data_ptr<float>());
  return with_heads(std::move(out), actor, critic);
}

PolicyOutput RecurrentActorCriticImpl::forward(const torch::Tensor& window, const torch::Tensor& mask) {
  return forward_mode(window, mask, spec_.mode);
}

void RecurrentActorCriticImpl::check_inputs(const torch::Tensor& window, const torch::Tensor& mask) const {
  TORCH_CHECK(window.dim() == 3 && window.size(2) == spec_.observation_size, "expected window [B, T, ",
              spec_.observation_size, "], got ", window.sizes());
  TORCH_CHECK(mask.dim() == 2 && mask.size(0) == window.size(0) && mask.size(1) == window.size(1),
              "expected mask [B, T] matching the window, got ", mask.sizes());
}

torch::Tensor RecurrentActorCriticImpl::forward_logits(const torch::Tensor& window, const torch::Tensor& mask) {
  check_inputs(window, mask);
  if (fused_inference(window)) return forward_fused(window, mask, spec_.mode, Outputs::logits).logits;
  return forward(window, mask).logits;  // LibTorch's path
}

PolicyValue RecurrentActorCriticImpl::forward_policy_value(const torch::Tensor& window, const torch::Tensor& mask) {
  check_inputs(window, mask);
  const PolicyOutput out = fused_inference(window) ? forward_fused(window, mask, spec_.mode, Outputs::policy_value)
                                                   : forward(window, mask);  // LibTorch's path
  return {out.logits, out.value};
}

PolicyOutput RecurrentActorCriticImpl::forward_mode(const torch::Tensor& window, const torch::Tensor& mask,
                                                    const std::string& mode) {
  check_inputs(window, mask);
  PolicyOutput out;
  torch::Tensor h;
  if (fused_inference(window)) return forward_fused(window, mask, mode);
  if (fused_training(window)) return forward_training(window, mask, mode);
  // Selective activation: only the path(s) of the mode run.
  if (mode == "dual") {
    const torch::Tensor hb = run_path("bi", window, mask);
    const torch::Tensor hu = run_path("uni", window, mask);
    const int64_t newest = window.size(1) - 1;
    out.hidden = {{"bi", hb.select(1, newest)}, {"uni", hu.select(1, newest)}};
    h = 0.5 * (hb + hu);
  } else {
    TORCH_CHECK(paths_.count(mode) > 0, "model ", spec_.kind, " has no path '", mode, "'");
    h = run_path(mode, window, mask);
    out.hidden = {{mode, h.select(1, window.size(1) - 1)}};
  }
  const torch::Tensor newest = window.select(1, window.size(1) - 1);
  auto actor = actor_->forward(h, mask, newest);
  auto critic = critic_->forward(h, mask, newest);
  return with_heads(std::move(out), actor, critic);
}

}  // namespace exac::models
