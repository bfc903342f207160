#include "models/recurrent.hpp"

#include <torch/nn/init.h>
#include <torch/torch.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "models/executors/fused_gru.hpp"
#include "models/executors/fused_model.hpp"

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

std::vector<PathMode> mode_paths(PathMode mode) {
  return mode == PathMode::kDual ? std::vector<PathMode>{PathMode::kBi, PathMode::kUni}
                                 : std::vector<PathMode>{mode};
}

float path_weight(PathMode mode) { return mode == PathMode::kDual ? 0.5f : 1.0f; }

PolicyOutput with_heads(PolicyOutput out, const AttentionHeadImpl::Output& actor,
                        const AttentionHeadImpl::Output& critic) {
  out.logits = actor.out;
  out.value = critic.out.squeeze(-1);
  out.actor_attention = actor.attention;
  out.critic_attention = critic.attention;
  return out;
}

WindowGRUImpl::WindowGRUImpl(int64_t input, int64_t hidden, bool bidirectional, GruBackend backend)
    : bidirectional_(bidirectional) {
  if (backend == GruBackend::kFused) fused_ = std::make_shared<FusedGru>();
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
  if (fused_ && fused_->applies(x))
    return fused_->forward(x, mask, forward_, bidirectional_ ? &backward_ : nullptr);
  return forward_reference(x, mask);
}

torch::Tensor WindowGRUImpl::forward_reference(const torch::Tensor& x, const torch::Tensor& mask) {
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

torch::Tensor WindowGRUImpl::step(const torch::Tensor& x, const torch::Tensor& h) {
  ++calls_;
  if (fused_ && fused_->applies(x))
    return fused_->carried(x.unsqueeze(0), h, torch::Tensor(), 1, forward_).squeeze(0);
  return std::get<0>(forward_->forward(x.unsqueeze(1), h.unsqueeze(0))).squeeze(1);
}

torch::Tensor WindowGRUImpl::step_backward(const torch::Tensor& x) {
  TORCH_CHECK(bidirectional_, "step_backward: this GRU has no backward direction");
  ++calls_;
  const torch::Tensor zero = torch::zeros({x.size(0), backward_->options.hidden_size()}, x.options());
  if (fused_ && fused_->applies(x))
    return fused_->carried(x.unsqueeze(0), zero, torch::Tensor(), 1, backward_, 1).squeeze(0);
  return std::get<0>(backward_->forward(x.unsqueeze(1), zero.unsqueeze(0))).squeeze(1);
}

bool WindowGRUImpl::step_host(const float* x, const float* h, int64_t rows, float* dst) {
  if (!fused_) return false;
  ++calls_;
  fused_->step_host(x, h, rows, dst, forward_);
  return true;
}

torch::Tensor WindowGRUImpl::sequence(const torch::Tensor& x, const torch::Tensor& h0,
                                      const torch::Tensor& keep, int64_t bptt) {
  ++calls_;
  if (fused_ && fused_->applies(x)) return fused_->carried(x, h0, keep, bptt, forward_);
  const torch::Tensor k = keep.to(h0.dtype()).unsqueeze(-1);  // [L, B, 1]
  torch::Tensor h = h0;
  std::vector<torch::Tensor> states;
  states.reserve(static_cast<size_t>(x.size(0)));
  for (int64_t t = 0; t < x.size(0); ++t) {
    if (t > 0 && t % bptt == 0) h = h.detach();  // truncated BPTT
    h = std::get<0>(forward_->forward(x[t].unsqueeze(1), (h * k[t]).unsqueeze(0))).squeeze(1);
    states.push_back(h);
  }
  return torch::stack(states);
}

AttentionHeadImpl::AttentionHeadImpl(int64_t hidden, int64_t features, int64_t out, double dropout)
    : dropout_(dropout), features_(features) {
  score_ = register_module("score", orthogonal_linear(hidden, 1, 1.0));
  feature_ = register_module("feature", orthogonal_linear(hidden, features, 1.0));
  hidden_ = register_module("hidden", orthogonal_linear(hidden + features, hidden, std::sqrt(2.0)));
  out_ = register_module("out", orthogonal_linear(hidden, out, out == 1 ? 1.0 : 0.01));
}

torch::Tensor AttentionHeadImpl::dropout_keep(int64_t rows, int64_t cols) {
  return torch::bernoulli(torch::full({rows, cols}, 1.0 - dropout_), generator_) / (1.0 - dropout_);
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
  const GruBackend backend = spec.gru_backend;
  auto add = [&](PathMode name, bool norm, bool project) {
    const bool bi = name == PathMode::kBi;
    const std::string prefix = path_mode_name(name);
    Path p;
    p.gru = register_module(prefix + "_gru", WindowGRU(f, h, bi, backend));
    const int64_t width = bi ? 2 * h : h;
    if (norm)
      p.norm = register_module(prefix + "_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({width})));
    if (project) p.project = register_module(prefix + "_project", orthogonal_linear(width, h, 1.0));
    paths_[name] = p;
  };
  int64_t head_width = h;
  switch (spec.kind) {
    case ModelKind::kModel1:
    case ModelKind::kModel2:
      add(PathMode::kUni, false, false);
      spec_.mode = PathMode::kUni;
      break;
    case ModelKind::kModel3:
      add(PathMode::kBi, false, false);
      head_width = 2 * h;
      spec_.mode = PathMode::kBi;
      break;
    case ModelKind::kModel4:
      add(PathMode::kBi, true, true);  // BiGRU -> LayerNorm(2H) -> H, so that the heads are shared
      add(PathMode::kUni, true, false);
      if (spec.mode == PathMode::kNone) throw std::invalid_argument("model4 needs a mode: bi, uni or dual");
      break;
    default:
      throw std::invalid_argument(std::string("RecurrentActorCritic: ") + model_kind_name(spec.kind) +
                                  " is not a recurrent model");
  }
  actor_ = register_module("actor", AttentionHead(head_width, f, spec.num_actions, spec.dropout));
  critic_ = register_module("critic", AttentionHead(head_width, f, 1, spec.dropout));
  register_action_parameters(spec);
  if (backend == GruBackend::kFused) fused_ = std::make_shared<FusedModel>(*this);
}

std::vector<PathMode> RecurrentActorCriticImpl::switchable_modes() const {
  if (has_path_modes(spec_.kind)) return {PathMode::kBi, PathMode::kUni};
  return {};
}

void RecurrentActorCriticImpl::set_mode(PathMode mode) {
  const bool ok = has_path_modes(spec_.kind) ? mode != PathMode::kNone : mode == spec_.mode;
  if (!ok)
    throw std::invalid_argument(std::string("model ") + model_kind_name(spec_.kind) + " has no mode '" +
                                path_mode_name(mode) + "'");
  spec_.mode = mode;
}

void RecurrentActorCriticImpl::set_generator(const at::Generator& g) {
  actor_->set_generator(g);
  critic_->set_generator(g);
}

torch::Tensor RecurrentActorCriticImpl::run_path(PathMode name, const torch::Tensor& window,
                                                 const torch::Tensor& mask, bool project) {
  Path& p = paths_.at(name);
  torch::Tensor h = p.gru->forward(window, mask);
  if (p.norm) h = p.norm->forward(h);
  if (project && p.project) h = p.project->forward(h);
  return h;
}

PolicyOutput RecurrentActorCriticImpl::forward(const torch::Tensor& window, const torch::Tensor& mask) {
  return forward_mode(window, mask, spec_.mode);
}

void RecurrentActorCriticImpl::check_inputs(const torch::Tensor& window, const torch::Tensor& mask,
                                            PathMode mode) const {
  TORCH_CHECK(window.dim() == 3 && window.size(2) == spec_.observation_size, "expected window [B, T, ",
              spec_.observation_size, "], got ", window.sizes());
  TORCH_CHECK(mask.dim() == 2 && mask.size(0) == window.size(0) && mask.size(1) == window.size(1),
              "expected mask [B, T] matching the window, got ", mask.sizes());
  // Every call checks this (acting included): no vector of paths to build.
  const auto has = [this](PathMode p) { return paths_.count(p) > 0; };
  const bool ok = mode == PathMode::kDual ? has(PathMode::kBi) && has(PathMode::kUni) : has(mode);
  TORCH_CHECK(ok, "model ", model_kind_name(spec_.kind), " has no path '", path_mode_name(mode), "'");
}

bool RecurrentActorCriticImpl::fused_infers(const torch::Tensor& window) const {
  return !carried() && fused_ && fused_->inference_applies(window);
}

torch::Tensor RecurrentActorCriticImpl::forward_logits(const torch::Tensor& window,
                                                       const torch::Tensor& mask) {
  check_inputs(window, mask, spec_.mode);
  if (fused_infers(window))
    return fused_->infer(window, mask, spec_.mode, FusedModel::Outputs::kLogits).logits;
  return forward(window, mask).logits;
}

PolicyValue RecurrentActorCriticImpl::forward_policy_value(const torch::Tensor& window,
                                                           const torch::Tensor& mask) {
  check_inputs(window, mask, spec_.mode);
  const PolicyOutput out = fused_infers(window)
                               ? fused_->infer(window, mask, spec_.mode, FusedModel::Outputs::kPolicyValue)
                               : forward(window, mask);
  return {out.logits, out.value};
}

PolicyOutput RecurrentActorCriticImpl::forward_mode(const torch::Tensor& window, const torch::Tensor& mask,
                                                    PathMode mode) {
  check_inputs(window, mask, mode);
  if (carried()) {
    // The window from a zero state: the GRU's state after its real steps,
    // and (model4's bi path) the one before the newest step.
    const int64_t t = window.size(1);
    const torch::Tensor all = paths_.at(PathMode::kUni).gru->forward(window, mask);
    const torch::Tensor h = all.select(1, t - 1);
    const torch::Tensor prev =
        t > 1 ? all.select(1, t - 2) * mask.select(1, t - 2).unsqueeze(-1).to(all.dtype())
              : torch::zeros_like(h);
    const torch::Tensor newest = window.select(1, t - 1);
    return carried_output(carried_read(prev, h, newest, mode), newest);
  }
  if (fused_infers(window)) return fused_->infer(window, mask, mode);
  if (fused_ && fused_->training_applies(window)) return fused_->train(window, mask, mode);
  // The reference: LibTorch's ops. Selective activation: only the path(s) of the mode run.
  PolicyOutput out;
  torch::Tensor h;
  const int64_t newest_step = window.size(1) - 1;
  if (mode == PathMode::kDual) {
    const torch::Tensor hb = run_path(PathMode::kBi, window, mask);
    const torch::Tensor hu = run_path(PathMode::kUni, window, mask);
    out.hidden = {{"bi", hb.select(1, newest_step)}, {"uni", hu.select(1, newest_step)}};
    h = 0.5 * (hb + hu);
  } else {
    h = run_path(mode, window, mask);
    out.hidden = {{path_mode_name(mode), h.select(1, newest_step)}};
  }
  const torch::Tensor newest = window.select(1, newest_step);
  auto actor = actor_->forward(h, mask, newest);
  auto critic = critic_->forward(h, mask, newest);
  return with_heads(std::move(out), actor, critic);
}

PolicyOutput RecurrentActorCriticImpl::carried_heads(const torch::Tensor& h, const torch::Tensor& newest) {
  // The critic reads the same memory; unless critic_trains_memory, its
  // gradient stops there, so that fitting returns far from the critic's start
  // cannot saturate the carried state (docs/memory.md, "Value scale").
  const torch::Tensor critic_h = spec_.critic_trains_memory ? h : h.detach();
  if (fused_ && fused_->training_applies(h)) return fused_->carried_heads(h, critic_h, newest);
  const torch::Tensor one = torch::ones({h.size(0), 1}, h.options().dtype(torch::kFloat));
  PolicyOutput out;
  out.hidden = {{path_mode_name(PathMode::kUni), h}};
  auto actor = actor_->forward(h.unsqueeze(1), one, newest);
  auto critic = critic_->forward(critic_h.unsqueeze(1), one, newest);
  return with_heads(std::move(out), actor, critic);
}

RecurrentActorCriticImpl::CarriedRead RecurrentActorCriticImpl::carried_read(const torch::Tensor& prev,
                                                                             const torch::Tensor& h,
                                                                             const torch::Tensor& obs,
                                                                             PathMode mode) {
  if (!has_path_modes(spec_.kind)) return {h, {{path_mode_name(PathMode::kUni), h}}};
  CarriedRead read;
  torch::Tensor bi, uni;
  if (mode != PathMode::kUni) {
    Path& p = paths_.at(PathMode::kBi);
    bi = p.project->forward(
        p.norm->forward(torch::cat({p.gru->step(obs, prev), p.gru->step_backward(obs)}, -1)));
    read.hidden[path_mode_name(PathMode::kBi)] = bi;
  }
  if (mode != PathMode::kBi) {
    uni = paths_.at(PathMode::kUni).norm->forward(h);
    read.hidden[path_mode_name(PathMode::kUni)] = uni;
  }
  read.heads = mode == PathMode::kDual ? 0.5 * (bi + uni) : mode == PathMode::kBi ? bi : uni;
  return read;
}

PolicyOutput RecurrentActorCriticImpl::carried_output(const CarriedRead& read, const torch::Tensor& obs) {
  PolicyOutput out = carried_heads(read.heads, obs);
  out.hidden = read.hidden;
  return out;
}

void RecurrentActorCriticImpl::check_step_inputs(const torch::Tensor& obs, const torch::Tensor& state) const {
  TORCH_CHECK(carried(), "model ", model_kind_name(spec_.kind), " reads windows, it carries no state");
  TORCH_CHECK(obs.dim() == 2 && obs.size(1) == spec_.observation_size, "expected observations [B, ",
              spec_.observation_size, "], got ", obs.sizes());
  TORCH_CHECK(state.dim() == 2 && state.size(0) == obs.size(0) && state.size(1) == spec_.hidden,
              "expected state [B, ", spec_.hidden, "] matching the observations, got ", state.sizes());
}

void RecurrentActorCriticImpl::check_sequence_inputs(const torch::Tensor& obs, const torch::Tensor& starts,
                                                     const torch::Tensor& state, int64_t bptt) const {
  TORCH_CHECK(carried(), "model ", model_kind_name(spec_.kind), " reads windows, it carries no state");
  TORCH_CHECK(obs.dim() == 3 && obs.size(2) == spec_.observation_size, "expected observations [L, B, ",
              spec_.observation_size, "], got ", obs.sizes());
  const int64_t l = obs.size(0), b = obs.size(1);
  TORCH_CHECK(starts.dim() == 2 && starts.size(0) == l && starts.size(1) == b,
              "expected starts [L, B] matching the observations, got ", starts.sizes());
  TORCH_CHECK(state.dim() == 2 && state.size(0) == b && state.size(1) == spec_.hidden, "expected state [B, ",
              spec_.hidden, "], got ", state.sizes());
  TORCH_CHECK(bptt >= 1, "bptt must be >= 1, got ", bptt);
}

CarriedStep RecurrentActorCriticImpl::forward_step(const torch::Tensor& obs, const torch::Tensor& state) {
  check_step_inputs(obs, state);
  const torch::Tensor h = paths_.at(PathMode::kUni).gru->step(obs, state);
  return {carried_output(carried_read(state, h, obs, spec_.mode), obs), h};
}

CarriedStep RecurrentActorCriticImpl::forward_step_policy_value(const torch::Tensor& obs,
                                                                const torch::Tensor& state) {
  if (!carried() || !fused_ || !fused_->inference_applies(obs)) return forward_step(obs, state);
  check_step_inputs(obs, state);
  if (!has_path_modes(spec_.kind) && obs.scalar_type() == torch::kFloat &&
      state.scalar_type() == torch::kFloat && obs.is_contiguous() && state.is_contiguous()) {
    // Acting's common case on host floats: the same kernels without the
    // tensor operations between them, which cost about as much as the
    // kernels at B = 1 (docs/memory.md, "Speed").
    const int64_t rows = obs.size(0);
    CarriedStep step;
    step.state = torch::empty({rows, spec_.hidden});
    step.out.logits = torch::empty({rows, spec_.num_actions});
    step.out.value = torch::empty({rows});
    const float* x = obs.data_ptr<float>();
    const bool stepped = paths_.at(PathMode::kUni)
                             .gru->step_host(x, state.data_ptr<float>(), rows, step.state.data_ptr<float>());
    TORCH_CHECK(stepped, "internal error: the fused model's GRU has no fused executor");
    fused_->carried_policy_value_host(step.state.data_ptr<float>(), x, rows,
                                      step.out.logits.data_ptr<float>(), step.out.value.data_ptr<float>());
    return step;
  }
  const torch::Tensor h = paths_.at(PathMode::kUni).gru->step(obs, state);
  const torch::Tensor heads = has_path_modes(spec_.kind) ? carried_read(state, h, obs, spec_.mode).heads : h;
  return {fused_->carried_policy_value(heads, obs), h};
}

PolicyOutput RecurrentActorCriticImpl::forward_sequence_mode(const torch::Tensor& obs,
                                                             const torch::Tensor& starts,
                                                             const torch::Tensor& state, int64_t bptt,
                                                             PathMode mode) {
  check_sequence_inputs(obs, starts, state, bptt);
  const int64_t l = obs.size(0), b = obs.size(1);
  const torch::Tensor keep = 1 - starts.to(state.dtype());
  const torch::Tensor states = paths_.at(PathMode::kUni).gru->sequence(obs, state, keep, bptt);
  const torch::Tensor flat_obs = obs.reshape({l * b, obs.size(2)});
  const torch::Tensor flat = states.reshape({l * b, spec_.hidden});
  if (!has_path_modes(spec_.kind)) return carried_heads(flat, flat_obs);
  torch::Tensor prev = flat;  // model4's uni path reads no previous state
  if (mode != PathMode::kUni) {
    // The state each step started from, as the recurrence saw it: the
    // segment's initial state, or the step before, detached where truncated
    // BPTT cuts, zeroed where an episode begins.
    std::vector<torch::Tensor> parts;
    for (int64_t k0 = 0; k0 < l; k0 += bptt) {
      parts.push_back((k0 == 0 ? state : states[k0 - 1].detach()).unsqueeze(0));
      const int64_t n = std::min(bptt, l - k0);
      if (n > 1) parts.push_back(states.narrow(0, k0, n - 1));
    }
    prev = (torch::cat(parts) * keep.unsqueeze(-1)).reshape({l * b, spec_.hidden});
  }
  return carried_output(carried_read(prev, flat, flat_obs, mode), flat_obs);
}

PolicyOutput RecurrentActorCriticImpl::forward_sequence_last(const torch::Tensor& obs,
                                                             const torch::Tensor& starts,
                                                             const torch::Tensor& state) {
  const int64_t l = obs.size(0);
  check_sequence_inputs(obs, starts, state, l);
  const torch::Tensor keep = 1 - starts.to(state.dtype());
  const torch::Tensor states = paths_.at(PathMode::kUni).gru->sequence(obs, state, keep, l);
  const torch::Tensor h = states[l - 1], newest = obs[l - 1];
  const torch::Tensor prev = (l > 1 ? states[l - 2] : state) * keep[l - 1].unsqueeze(-1);
  return carried_output(carried_read(prev, h, newest, spec_.mode), newest);
}

}  // namespace exac::models
