#include "src/explain/recorder.hpp"

#include <fmt/format.h>
#include <torch/torch.h>

#include <algorithm>
#include <atomic>
#include <cmath>

#include "src/common/parallel.hpp"
#include "src/explain/sanity.hpp"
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

LagProfile lag_profile(const std::vector<float>& saliency, int64_t steps, int64_t window, int64_t features) {
  LagProfile p;
  p.mass.assign(window, 0.0);
  for (int64_t i = 0; i < steps; ++i)
    for (int64_t t = 0; t < window; ++t)
      for (int64_t f = 0; f < features; ++f)
        p.mass[window - 1 - t] += std::abs(saliency[(i * window + t) * features + f]);
  double total = 0.0;
  for (double v : p.mass) total += v;
  if (total <= 0) return p;
  double seen = 0.0;
  bool half = false, most = false;
  for (int64_t lag = 0; lag < window; ++lag) {
    p.mass[lag] /= total;
    seen += p.mass[lag];
    if (!half && seen >= 0.5) p.median = lag, half = true;
    if (!most && seen >= 0.9) p.p90 = lag, most = true;
  }
  if (!most) p.p90 = window - 1;  // rounding: the last lag holds what is left
  if (!half) p.median = window - 1;
  return p;
}

std::string policy_target(const Recording& r) {
  if (!r.continuous) return "the chosen action's log-probability";
  const auto k = static_cast<size_t>(r.value_index);
  return "the policy's mean " +
         (k < r.action_names.size() ? r.action_names[k] : "value " + std::to_string(k));
}

void validate(const RecordOptions& o) {
  if (o.episodes <= 0 || o.episodes > 10000)
    throw io::UsageError("--episodes must be in [1, 10000], got " + std::to_string(o.episodes));
  if (o.seed > rl::kMaxEpisodeSeed - static_cast<uint64_t>(o.episodes))
    throw io::UsageError("--seed + --episodes must stay within " + std::to_string(rl::kMaxEpisodeSeed));
  if (o.integrated && o.ig_steps < 1)
    throw io::UsageError("--ig-steps must be >= 1, got " + std::to_string(o.ig_steps));
  if (o.horizon < 0 || o.horizon > 4096)
    throw io::UsageError("--horizon must be in [1, 4096] (0: the default), got " + std::to_string(o.horizon));
  if (o.action_value < -1)
    throw io::UsageError("--action-value must be >= 0, got " + std::to_string(o.action_value));
  if (o.checks && (o.check_samples < 1 || o.check_samples > 100000))
    throw io::UsageError("--check-samples must be in [1, 100000], got " + std::to_string(o.check_samples));
}

namespace {

// Steps are recorded in play order (interleaved across episodes): sort them
// by episode, then step, with the windows and masks kept for saliency.
void sort_by_episode(Recording& r) {
  const int64_t t = r.window, f = r.features;
  std::vector<int64_t> order(r.steps);
  for (int64_t i = 0; i < r.steps; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](int64_t a, int64_t c) { return r.episode[a] < r.episode[c]; });
  auto permute = [&](auto& v, int64_t width) {
    if (v.empty()) return;  // carried memory: the horizon windows are built after sorting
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
  permute(r.action_values, r.actions);
  permute(r.mean, r.actions);
  permute(r.value, 1);
  permute(r.truth, static_cast<int64_t>(r.truth_variables.size()));
  permute(r.windows, t * f);
  permute(r.masks, t);
  if (!r.actor_temporal.empty()) {
    permute(r.actor_temporal, t);
    permute(r.critic_temporal, t);
    permute(r.actor_feature, f);
    permute(r.critic_feature, f);
  }
  for (auto& [path, h] : r.hidden) permute(h, r.hidden_size[path]);
  permute(r.state, r.state_size);
}

// Carried memory: each row's horizon window (its last T normalised
// observations, masked before the episode's start) and the state before it,
// from the sorted recording (an episode's rows are contiguous, in step order).
void horizon_inputs(Recording& r) {
  const int64_t n = r.steps, t = r.window, f = r.features, s = r.state_size;
  r.windows.assign(n * t * f, 0.f);
  r.masks.assign(n * t, 0.f);
  r.initial.assign(n * s, 0.f);
  for (int64_t i = 0; i < n; ++i) {
    const int64_t step = r.step[i];
    for (int64_t p = 0; p < t; ++p) {
      const int64_t back = t - 1 - p;
      if (back > step) continue;
      std::copy(r.normalized.begin() + (i - back) * f, r.normalized.begin() + (i - back + 1) * f,
                r.windows.begin() + (i * t + p) * f);
      r.masks[i * t + p] = 1.f;
    }
    if (step >= t)
      std::copy(r.state.begin() + (i - t) * s, r.state.begin() + (i - t + 1) * s, r.initial.begin() + i * s);
  }
}

CheckInputs inputs(Recording& r) {
  const int64_t n = r.steps;
  // Continuous actions choose nothing: the mean of value_index stands for the decision.
  std::vector<int64_t> chosen(r.continuous ? std::vector<int64_t>(n, 0)
                                           : std::vector<int64_t>(r.action.begin(), r.action.end()));
  CheckInputs in{torch::from_blob(r.windows.data(), {n, r.window, r.features}),
                 torch::from_blob(r.masks.data(), {n, r.window}), torch::tensor(chosen, torch::kLong),
                 r.initial.empty() ? torch::Tensor() : torch::from_blob(r.initial.data(), {n, r.state_size})};
  if (r.continuous) {
    in.value_index = r.value_index;
    in.low = r.action_low[r.value_index];
    in.high = r.action_high[r.value_index];
  }
  return in;
}

// Saliency in batches over the recorded windows [N, T, F], on o.threads model copies.
void compute_saliency(models::ActorCriticImpl& model, const RecordOptions& o, Recording& r) {
  const int64_t n = r.steps, tf = r.window * r.features;
  SaliencyMaps maps;
  if (o.gradients) maps.grad_policy.assign(n * tf, 0.f), maps.grad_value.assign(n * tf, 0.f);
  if (o.integrated) maps.ig_policy.assign(n * tf, 0.f), maps.ig_value.assign(n * tf, 0.f);
  const CheckInputs all = inputs(r);
  const int threads = static_cast<int>(std::max<int64_t>(1, std::min<int64_t>(o.threads, n / 512 + 1)));
  std::vector<std::shared_ptr<models::ActorCriticImpl>> copies;
  for (int k = 1; k < threads; ++k) {
    copies.push_back(models::copy_model(model));
    copies.back()->eval();
  }
  const int64_t per = (n + threads - 1) / threads;
  std::atomic<int64_t> rows_done{0};
  if (o.progress) o.progress("saliency", 0, n, -1.0);
  run_parallel(threads, [&](int64_t k) {
    if (k > 0) at::set_num_threads(1);
    models::ActorCriticImpl& net = k == 0 ? model : *copies[k - 1];
    // Every thread counts its rows; the caller's thread (k = 0) reports them.
    const auto on_rows = [&, k](int64_t rows) {
      rows_done += rows;
      if (k == 0 && o.progress) o.progress("saliency", rows_done.load(), n, -1.0);
    };
    saliency_rows(net, all, std::min(n, k * per), std::min(n, (k + 1) * per), o, maps, on_rows);
  });
  if (o.progress) o.progress("saliency", n, n, -1.0);
  r.grad_policy = std::move(maps.grad_policy);
  r.grad_value = std::move(maps.grad_value);
  r.ig_policy = std::move(maps.ig_policy);
  r.ig_value = std::move(maps.ig_value);
}

// Model randomisation and deletion on o.check_samples evenly spaced steps.
SanityChecks sanity_checks(models::ActorCriticImpl& model, bool normalized, const RecordOptions& o,
                           Recording& r) {
  SanityChecks c;
  const int64_t n = r.steps, t = r.window, f = r.features, tf = t * f;
  const int64_t s = std::min(o.check_samples, n);
  for (int64_t i = 0; i < s; ++i) c.rows.push_back(i * n / s);
  const CheckInputs all = inputs(r);
  const torch::Tensor idx = torch::tensor(c.rows, torch::kLong);
  const CheckInputs in{
      all.windows.index_select(0, idx).contiguous(),
      all.masks.index_select(0, idx).contiguous(),
      all.chosen.index_select(0, idx).contiguous(),
      all.initial.defined() ? all.initial.index_select(0, idx).contiguous() : torch::Tensor(),
      all.value_index,
      all.low,
      all.high};
  auto subset = [&](const std::vector<float>& v) {
    std::vector<float> out;
    if (v.empty()) return out;
    for (int64_t i : c.rows) out.insert(out.end(), v.begin() + i * tf, v.begin() + (i + 1) * tf);
    return out;
  };
  SaliencyMaps trained{subset(r.grad_policy), subset(r.grad_value), subset(r.ig_policy), subset(r.ig_value)};
  // Progress: the randomisation cascade, then each deletion curve (the rankings and a random one).
  std::vector<std::pair<std::string, const std::vector<float>*>> rankings;
  if (!trained.grad_policy.empty()) rankings.emplace_back("gradient", &trained.grad_policy);
  if (!trained.ig_policy.empty()) rankings.emplace_back("integrated_gradients", &trained.ig_policy);
  const int64_t units = 2 + static_cast<int64_t>(rankings.size());
  int64_t done = 0;
  if (o.progress) o.progress("sanity checks", done, units, -1.0);
  c.randomisation = randomisation_check(model, in, trained, cascade(model), o, o.seed);
  if (o.progress) o.progress("sanity checks", ++done, units, -1.0);
  std::vector<float> replacement(f, 0.f);
  if (normalized) {
    c.replacement = "the normaliser's mean (0 in the model's input)";
  } else {
    for (int64_t i = 0; i < n; ++i)
      for (int64_t j = 0; j < f; ++j) replacement[j] += r.normalized[i * f + j] / static_cast<float>(n);
    c.replacement = "each variable's mean over the recorded steps (the checkpoint does not normalise)";
  }
  c.deletion = deletion_curves(model, in, rankings, replacement, o.seed, [&] {
    if (o.progress) o.progress("sanity checks", ++done, units, -1.0);
  });
  return c;
}

// The recording's description of the checkpoint's model and environment (no steps yet).
Recording describe(const rl::LoadedCheckpoint& ck, const std::string& checkpoint) {
  const models::ActorCriticImpl& model = *ck.model;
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
  r.continuous = model.spec().continuous;
  r.action_low = model.spec().action_low;
  r.action_high = model.spec().action_high;
  r.truth_variables = envs::make_env(ck.env)->ground_truth_variables();
  return r;
}

// One step of greedy play into the recording: every episode still running,
// with what the forward pass `last` computed for it.
void record_step(const rl::StepView& v, const models::PolicyOutput& last, const torch::Tensor& state,
                 std::vector<int64_t>& length, Recording& r) {
  const int64_t b = static_cast<int64_t>(v.done.size()), f = r.features;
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
    if (r.continuous)
      r.action_values.insert(r.action_values.end(), v.action_values + i * r.actions,
                             v.action_values + (i + 1) * r.actions);
    else
      r.action.push_back(v.actions[i]);
    r.value.push_back(value.data_ptr<float>()[i]);
    const auto truth = v.envs[i]->ground_truth();
    r.truth.insert(r.truth.end(), truth.begin(), truth.end());
  }
  if (r.continuous)
    append(r.mean, last.logits.index_select(0, idx));
  else
    append(r.probs, torch::softmax(last.logits, -1).index_select(0, idx));
  if (r.state_size > 0) {
    // Carried memory: the state after the step; the horizon windows come after sorting. Its
    // heads' attention spans one step, which says nothing: not recorded.
    append(r.state, state.index_select(0, idx));
  } else {
    append(r.windows, v.window.index_select(0, idx));
    append(r.masks, v.mask.index_select(0, idx));
  }
  if (last.actor_attention.temporal.defined() && r.state_size == 0) {
    append(r.actor_temporal, last.actor_attention.temporal.index_select(0, idx));
    append(r.actor_feature, last.actor_attention.feature.index_select(0, idx));
    append(r.critic_temporal, last.critic_attention.temporal.index_select(0, idx));
    append(r.critic_feature, last.critic_attention.feature.index_select(0, idx));
  }
  for (const auto& [path, h] : last.hidden) {
    append(r.hidden[path], h.index_select(0, idx));
    r.hidden_size[path] = h.size(1);
  }
}

}  // namespace

Recording record(const std::string& checkpoint, const RecordOptions& o) {
  validate(o);
  rl::LoadedCheckpoint ck = rl::load_checkpoint(checkpoint);
  models::ActorCriticImpl& model = *ck.model;
  model.eval();
  at::set_num_threads(1);
  Recording r = describe(ck, checkpoint);
  if (r.continuous) {
    if (o.action_value >= r.actions)
      throw io::UsageError(fmt::format("--action-value must be in [0, {}] for {} ({} action value{}), got {}",
                                       r.actions - 1, r.env_name, r.actions, r.actions == 1 ? "" : "s",
                                       o.action_value));
    r.value_index = std::max<int64_t>(o.action_value, 0);
  } else if (o.action_value >= 0) {
    throw io::UsageError("--action-value applies to continuous actions; " + r.env_name +
                         " takes discrete ones, whose saliency is that of the chosen action");
  }
  const int t = static_cast<int>(r.window);
  r.state_size = model.state_size();
  if (r.state_size > 0)
    r.window = o.horizon > 0 ? o.horizon : RecordOptions::kDefaultHorizon;
  else if (o.horizon > 0)
    throw io::UsageError(fmt::format(
        "--horizon applies to carried memory; this {} reads a window of {} observations, which its "
        "explanation covers (docs/memory.md)",
        models::model_kind_name(r.model_kind), t));

  // Greedy play as exac evaluate plays it, recording every step of the episodes still running.
  models::PolicyOutput last;
  torch::Tensor last_state;
  auto policy = [&](const torch::Tensor& x, const torch::Tensor& m, const torch::Tensor& state) {
    if (r.state_size > 0) {
      models::CarriedStep step = model.forward_step(x.select(1, x.size(1) - 1), state);
      last = step.out;
      last_state = step.state;
      return rl::PolicyStep{last.logits, last.value, step.state, model.log_std()};
    }
    last = model.forward(x, m);
    return rl::PolicyStep{last.logits, last.value, {}, model.log_std()};
  };
  std::vector<int64_t> length(o.episodes, 0);
  // Progress as exac evaluate estimates it (episodes that end together).
  rl::EvaluationRequest request;
  request.episodes = o.episodes;
  if (o.progress)
    request.progress = [&o](int64_t finished, int64_t episodes, double work) {
      o.progress("recording episodes", finished, episodes, work);
    };
  const auto progress = rl::progress_observer(request);
  auto on_step = [&](const rl::StepView& v) {
    record_step(v, last, last_state, length, r);
    if (progress) progress(v);
  };
  {
    torch::NoGradGuard no_grad;
    r.episode_rewards =
        rl::play_episodes(policy, t, r.actions, ck.env.normalize ? &ck.normalizer : nullptr, ck.env,
                          rl::PlayOptions(o.episodes, o.seed).observe(on_step), r.state_size);
  }
  r.steps = static_cast<int64_t>(r.episode.size());
  if (o.progress) o.progress("recording episodes", o.episodes, o.episodes, 1.0);
  sort_by_episode(r);
  if (r.state_size > 0) horizon_inputs(r);
  if (o.played) o.played(r);
  if (o.gradients || o.integrated) compute_saliency(model, o, r);
  // Values in reward units, as exac evaluate --values reports them (the
  // checks below compare ranks, which a positive scale leaves alone).
  r.value_scale = rl::critic_value_scale(ck.header);
  if (r.value_scale != 1.0)
    for (auto* v : {&r.value, &r.grad_value, &r.ig_value})
      for (float& x : *v) x = static_cast<float>(x * r.value_scale);
  if (o.checks && (o.gradients || o.integrated)) r.checks = sanity_checks(model, ck.env.normalize, o, r);
  return r;
}

}  // namespace exac::explain
