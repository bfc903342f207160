#include "models/recurrent.hpp"

#include <torch/nn/init.h>
#include <torch/torch.h>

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

}  // namespace

WindowGRUImpl::WindowGRUImpl(int64_t input, int64_t hidden, bool bidirectional)
    : bidirectional_(bidirectional) {
  forward_ =
      register_module("forward", torch::nn::GRU(torch::nn::GRUOptions(input, hidden).batch_first(true)));
  if (bidirectional)
    backward_ =
        register_module("backward", torch::nn::GRU(torch::nn::GRUOptions(input, hidden).batch_first(true)));
}

torch::Tensor WindowGRUImpl::forward(const torch::Tensor& x, const torch::Tensor& mask) {
  TORCH_CHECK(x.dim() == 3, "expected window [B, T, F], got ", x.sizes());
  ++calls_;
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

RecurrentActorCriticImpl::RecurrentActorCriticImpl(const ModelSpec& spec) : spec_(spec) {
  const int64_t f = spec.observation_size, h = spec.hidden;
  if (spec.window < 1)
    throw std::invalid_argument("model.window must be >= 1, got " + std::to_string(spec.window));
  auto add = [&](const std::string& name, bool bi, bool norm, bool project) {
    Path p;
    p.gru = register_module(name + "_gru", WindowGRU(f, h, bi));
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
                                                 const torch::Tensor& mask) {
  Path& p = paths_.at(name);
  torch::Tensor h = p.gru->forward(window, mask);
  if (p.norm) h = p.norm->forward(h);
  if (p.project) h = p.project->forward(h);
  return h;
}

PolicyOutput RecurrentActorCriticImpl::forward(const torch::Tensor& window, const torch::Tensor& mask) {
  return forward_mode(window, mask, spec_.mode);
}

PolicyOutput RecurrentActorCriticImpl::forward_mode(const torch::Tensor& window, const torch::Tensor& mask,
                                                    const std::string& mode) {
  TORCH_CHECK(window.dim() == 3 && window.size(2) == spec_.observation_size, "expected window [B, T, ",
              spec_.observation_size, "], got ", window.sizes());
  TORCH_CHECK(mask.dim() == 2 && mask.size(0) == window.size(0) && mask.size(1) == window.size(1),
              "expected mask [B, T] matching the window, got ", mask.sizes());
  PolicyOutput out;
  torch::Tensor h;
  // Selective activation: only the path(s) of the mode run.
  if (mode == "dual") {
    const torch::Tensor hb = run_path("bi", window, mask);
    const torch::Tensor hu = run_path("uni", window, mask);
    out.hidden = {{"bi", hb}, {"uni", hu}};
    h = 0.5 * (hb + hu);
  } else {
    TORCH_CHECK(paths_.count(mode) > 0, "model ", spec_.kind, " has no path '", mode, "'");
    h = run_path(mode, window, mask);
    out.hidden = {{mode, h}};
  }
  const torch::Tensor newest = window.select(1, window.size(1) - 1);
  auto actor = actor_->forward(h, mask, newest);
  auto critic = critic_->forward(h, mask, newest);
  out.logits = actor.out;
  out.value = critic.out.squeeze(-1);
  out.actor_attention = actor.attention;
  out.critic_attention = critic.attention;
  return out;
}

}  // namespace exac::models
