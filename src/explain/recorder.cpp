#include "src/explain/recorder.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "src/common/parallel.hpp"
#include "src/io/config.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/evaluation.hpp"
#include "src/rl/play.hpp"

namespace exac::explain {
namespace {

void append(std::vector<float>& out, const torch::Tensor& t) {
  const torch::Tensor c = t.detach().to(torch::kFloat).contiguous();
  out.insert(out.end(), c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

struct Targets {
  torch::Tensor policy, value;  // [B] per row: log pi(chosen | window), V(window)
};

Targets targets(models::ActorCriticImpl& model, const torch::Tensor& x, const torch::Tensor& mask,
                const torch::Tensor& chosen) {
  const auto out = model.forward(x, mask);
  return {torch::log_softmax(out.logits, -1).gather(1, chosen.unsqueeze(1)).squeeze(1), out.value};
}

// Saliency of rows [begin, end) into the [N, T, F] outputs.
void saliency_rows(models::ActorCriticImpl& model, const torch::Tensor& windows, const torch::Tensor& masks,
                   const torch::Tensor& chosen, int64_t begin, int64_t end, const RecordOptions& o,
                   Recording& r) {
  constexpr int64_t kChunk = 512;
  const int64_t tf = r.window * r.features;
  auto store = [&](std::vector<float>& out, int64_t row, const torch::Tensor& t) {
    const torch::Tensor c = t.detach().to(torch::kFloat).contiguous();
    std::copy(c.data_ptr<float>(), c.data_ptr<float>() + c.numel(), out.begin() + row * tf);
  };
  for (int64_t b = begin; b < end; b += kChunk) {
    const int64_t e = std::min(end, b + kChunk);
    const torch::Tensor x = windows.slice(0, b, e), m = masks.slice(0, b, e), a = chosen.slice(0, b, e);
    if (o.gradients) {
      const torch::Tensor xg = x.clone().requires_grad_(true);
      const Targets t = targets(model, xg, m, a);
      const auto gp = torch::autograd::grad({t.policy.sum()}, {xg}, {}, /*retain_graph=*/true)[0];
      const auto gv = torch::autograd::grad({t.value.sum()}, {xg})[0];
      store(r.grad_policy, b, gp.abs());
      store(r.grad_value, b, gv.abs());
    }
    if (o.integrated) {
      // Integrated gradients from the zero window (the normalised mean state),
      // midpoint rule: x * mean_k grad f(alpha_k x), alpha_k = (k - 0.5) / m.
      torch::Tensor sp = torch::zeros_like(x), sv = torch::zeros_like(x);
      for (int k = 1; k <= o.ig_steps; ++k) {
        const double alpha = (k - 0.5) / o.ig_steps;
        const torch::Tensor xa = (x * alpha).requires_grad_(true);
        const Targets t = targets(model, xa, m, a);
        sp += torch::autograd::grad({t.policy.sum()}, {xa}, {}, /*retain_graph=*/true)[0];
        sv += torch::autograd::grad({t.value.sum()}, {xa})[0];
      }
      store(r.ig_policy, b, x * sp / o.ig_steps);
      store(r.ig_value, b, x * sv / o.ig_steps);
    }
  }
}

}  // namespace

std::vector<double> importance(const std::vector<float>& saliency, int64_t steps, int64_t window,
                               int64_t features) {
  std::vector<double> out(features, 0.0);
  for (int64_t i = 0; i < steps; ++i)
    for (int64_t t = 0; t < window; ++t)
      for (int64_t f = 0; f < features; ++f) out[f] += std::abs(saliency[(i * window + t) * features + f]);
  double total = 0.0;
  for (double v : out) total += v;
  if (total > 0)
    for (double& v : out) v /= total;
  return out;
}

void validate(const RecordOptions& o) {
  if (o.episodes <= 0 || o.episodes > 10000)
    throw io::UsageError("--episodes must be in [1, 10000], got " + std::to_string(o.episodes));
  if (o.seed > rl::kMaxEpisodeSeed - static_cast<uint64_t>(o.episodes))
    throw io::UsageError("--seed + --episodes must stay within " + std::to_string(rl::kMaxEpisodeSeed));
  if (o.integrated && o.ig_steps < 1)
    throw io::UsageError("--ig-steps must be >= 1, got " + std::to_string(o.ig_steps));
}

namespace {

// Steps are recorded in play order (interleaved across episodes): sort them
// by episode, then step, with the windows and masks kept for saliency.
void sort_by_episode(Recording& r, std::vector<float>& windows, std::vector<float>& masks) {
  const int64_t t = r.window, f = r.features;
  std::vector<int64_t> order(r.steps);
  for (int64_t i = 0; i < r.steps; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](int64_t a, int64_t c) { return r.episode[a] < r.episode[c]; });
  auto permute = [&](auto& v, int64_t width) {
    auto copy = v;
    for (int64_t i = 0; i < r.steps; ++i)
      std::copy(copy.begin() + order[i] * width, copy.begin() + (order[i] + 1) * width,
                v.begin() + i * width);
  };
  permute(r.episode, 1);
  permute(r.step, 1);
  permute(r.raw, f);
  permute(r.normalized, f);
  permute(r.action, 1);
  permute(r.probs, r.actions);
  permute(r.value, 1);
  permute(windows, t * f);
  permute(masks, t);
  if (!r.actor_temporal.empty()) {
    permute(r.actor_temporal, t);
    permute(r.critic_temporal, t);
    permute(r.actor_feature, f);
    permute(r.critic_feature, f);
  }
  for (auto& [path, h] : r.hidden) permute(h, r.hidden_size[path]);
}

// Saliency in batches over the recorded windows [N, T, F], on o.threads model copies.
void compute_saliency(models::ActorCriticImpl& model, std::vector<float>& windows, std::vector<float>& masks,
                      const RecordOptions& o, Recording& r) {
  const int64_t t = r.window, f = r.features;
  const int64_t n = r.steps, tf = static_cast<int64_t>(t) * f;
  if (o.gradients) r.grad_policy.assign(n * tf, 0.f), r.grad_value.assign(n * tf, 0.f);
  if (o.integrated) r.ig_policy.assign(n * tf, 0.f), r.ig_value.assign(n * tf, 0.f);
  const torch::Tensor all_windows = torch::from_blob(windows.data(), {n, t, f});
  const torch::Tensor all_masks = torch::from_blob(masks.data(), {n, t});
  std::vector<int64_t> chosen64(r.action.begin(), r.action.end());
  const torch::Tensor chosen = torch::tensor(chosen64, torch::kLong);
  const int threads = static_cast<int>(std::max<int64_t>(1, std::min<int64_t>(o.threads, n / 512 + 1)));
  std::vector<std::shared_ptr<models::ActorCriticImpl>> copies;
  for (int k = 1; k < threads; ++k) {
    copies.push_back(models::copy_model(model));
    copies.back()->eval();
  }
  const int64_t per = (n + threads - 1) / threads;
  run_parallel(threads, [&](int64_t k) {
    if (k > 0) at::set_num_threads(1);
    models::ActorCriticImpl& net = k == 0 ? model : *copies[k - 1];
    saliency_rows(net, all_windows, all_masks, chosen, std::min(n, k * per), std::min(n, (k + 1) * per), o,
                  r);
  });
}

}  // namespace

Recording record(const std::string& checkpoint, const RecordOptions& o) {
  validate(o);
  rl::LoadedCheckpoint ck = rl::load_checkpoint(checkpoint);
  models::ActorCriticImpl& model = *ck.model;
  model.eval();
  at::set_num_threads(1);
  Recording r;
  r.checkpoint = checkpoint;
  r.model_kind = model.spec().kind;
  r.mode = model.mode();
  r.env_name = ck.env.name;
  r.variables = envs::observation_names(ck.env);
  r.action_names = envs::action_names(ck.env);
  r.window = model.window_length();
  r.features = model.spec().observation_size;
  r.actions = model.spec().num_actions;
  const int t = static_cast<int>(r.window), f = static_cast<int>(r.features);

  // Greedy play as exac evaluate plays it, recording every step of the episodes still running.
  models::PolicyOutput last;
  auto policy = [&](const torch::Tensor& x, const torch::Tensor& m) {
    last = model.forward(x, m);
    return last.logits;
  };
  std::vector<int64_t> length(o.episodes, 0);
  std::vector<float> windows, masks;  // [N, T, F], [N, T] for saliency
  auto on_step = [&](const rl::StepView& v) {
    const int64_t b = static_cast<int64_t>(v.done.size());
    std::vector<int64_t> rows;
    for (int64_t i = 0; i < b; ++i)
      if (!v.done[i]) rows.push_back(i);
    const torch::Tensor idx = torch::tensor(rows, torch::kLong);
    const torch::Tensor value = last.value.contiguous();
    for (int64_t i : rows) {
      r.episode.push_back(v.first_episode + i);
      r.step.push_back(length[v.first_episode + i]++);
      r.raw.insert(r.raw.end(), v.raw + i * f, v.raw + (i + 1) * f);
      r.normalized.insert(r.normalized.end(), v.obs + i * f, v.obs + (i + 1) * f);
      r.action.push_back(v.actions[i]);
      r.value.push_back(value.data_ptr<float>()[i]);
    }
    append(r.probs, torch::softmax(last.logits, -1).index_select(0, idx));
    append(windows, v.window.index_select(0, idx));
    append(masks, v.mask.index_select(0, idx));
    if (last.actor_attention.temporal.defined()) {
      append(r.actor_temporal, last.actor_attention.temporal.index_select(0, idx));
      append(r.actor_feature, last.actor_attention.feature.index_select(0, idx));
      append(r.critic_temporal, last.critic_attention.temporal.index_select(0, idx));
      append(r.critic_feature, last.critic_attention.feature.index_select(0, idx));
    }
    for (const auto& [path, h] : last.hidden) {
      append(r.hidden[path], h.index_select(0, idx));
      r.hidden_size[path] = h.size(1);
    }
    if (o.progress) o.progress(v.first_episode + (b - static_cast<int64_t>(rows.size())), o.episodes);
  };
  {
    torch::NoGradGuard no_grad;
    r.episode_rewards =
        rl::play_episodes(policy, t, r.actions, ck.env.normalize ? &ck.normalizer : nullptr, ck.env,
                          o.episodes, o.seed, /*sample=*/false, 0, torch::Device(torch::kCPU), on_step);
  }
  r.steps = static_cast<int64_t>(r.action.size());
  if (o.progress) o.progress(o.episodes, o.episodes);
  sort_by_episode(r, windows, masks);
  if (o.gradients || o.integrated) compute_saliency(model, windows, masks, o, r);
  return r;
}

}  // namespace exac::explain
