#include "src/rl/rollout.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>

#include "src/rl/play.hpp"
#include "src/rl/returns.hpp"

namespace exac::rl {

namespace {

// Every per-row tensor of `b` through `rows`; sequences: through `envs` on
// each tensor seen as [L, n, ...], and starts and state by env.
Minibatch map_rows(const Minibatch& b, const std::function<torch::Tensor(const torch::Tensor&)>& rows,
                   const std::function<torch::Tensor(const torch::Tensor&, int64_t)>& envs) {
  if (!b.sequences())
    return {rows(b.windows),
            rows(b.masks),
            rows(b.actions),
            rows(b.advantages),
            rows(b.returns),
            rows(b.logp),
            rows(b.values),
            {},
            {}};
  const int64_t l = b.starts.size(0), n = b.starts.size(1);
  auto by_env = [&](const torch::Tensor& x) {
    std::vector<int64_t> shape{l, n};
    for (int64_t d = 1; d < x.dim(); ++d) shape.push_back(x.size(d));
    torch::Tensor picked = envs(x.reshape(shape), 1);
    shape[1] = picked.size(1);
    shape.erase(shape.begin());
    shape[0] = l * picked.size(1);
    return picked.reshape(shape);
  };
  return {by_env(b.windows), by_env(b.masks),  by_env(b.actions), by_env(b.advantages), by_env(b.returns),
          by_env(b.logp),    by_env(b.values), envs(b.starts, 1), envs(b.state, 0)};
}

}  // namespace

Minibatch Minibatch::slice(int64_t start, int64_t length) const {
  return map_rows(
      *this, [&](const torch::Tensor& x) { return x.narrow(0, start, length); },
      [&](const torch::Tensor& x, int64_t dim) { return x.narrow(dim, start, length); });
}

Minibatch Minibatch::select(const torch::Tensor& index) const {
  return map_rows(
      *this, [&](const torch::Tensor& x) { return x.index_select(0, index); },
      [&](const torch::Tensor& x, int64_t dim) { return x.index_select(dim, index); });
}

models::PolicyOutput Minibatch::forward(models::ActorCriticImpl& net, int64_t bptt) const {
  if (!sequences()) return net.forward(windows, masks);
  const int64_t l = starts.size(0), n = starts.size(1);
  return net.forward_sequence(windows.reshape({l, n, windows.size(2)}), starts, state, bptt);
}

models::PolicyOutput Minibatch::forward_mode(models::ActorCriticImpl& net, int64_t bptt,
                                             models::PathMode mode) const {
  if (!sequences()) return net.forward_mode(windows, masks, mode);
  const int64_t l = starts.size(0), n = starts.size(1);
  return net.forward_sequence_mode(windows.reshape({l, n, windows.size(2)}), starts, state, bptt, mode);
}

void Rollout::resize(int64_t max_steps) {
  const auto rows = static_cast<size_t>(max_steps) * static_cast<size_t>(num_envs);
  windows.resize(rows * static_cast<size_t>(window) * static_cast<size_t>(features));
  masks.resize(rows * static_cast<size_t>(window));
  for (auto* v : {&values, &next_values, &rewards, &logp}) v->resize(rows);
  actions.resize(rows);
  action_values.resize(rows * static_cast<size_t>(action_size));
  terminated.resize(rows);
  ended.resize(rows);
  starts.resize(state_size > 0 ? rows : 0);
}

Minibatch Rollout::tensors(const torch::Device& device) {
  const int64_t n = rows();
  Minibatch b{torch::from_blob(windows.data(), {n, window, features}).to(device),
              torch::from_blob(masks.data(), {n, window}).to(device),
              action_size > 0 ? torch::from_blob(action_values.data(), {n, action_size}).to(device)
                              : torch::from_blob(actions.data(), {n, 1}, torch::kInt64).to(device),
              torch::from_blob(advantages.data(), {n}).to(device),
              torch::from_blob(returns.data(), {n}).to(device),
              torch::from_blob(logp.data(), {n}).to(device),
              torch::from_blob(values.data(), {n}).to(device),
              {},
              {}};
  if (state_size > 0) {
    b.starts = torch::from_blob(starts.data(), {steps, num_envs}).to(device);
    b.state = torch::from_blob(initial_state.data(), {num_envs, state_size}).to(device);
  }
  return b;
}

void shuffle_rows(std::vector<int64_t>& order, Rng& rng) {
  for (auto k = static_cast<int64_t>(order.size()) - 1; k > 0; --k)
    std::swap(order[k], order[static_cast<int64_t>(rng.uniform() * static_cast<double>(k + 1))]);
}

RolloutCollector::RolloutCollector(const envs::EnvSettings& env, int num_envs, uint64_t seed, int window)
    : normalize_(env.normalize),
      num_envs_(num_envs),
      window_(window),
      venv_(env, num_envs, seed),
      ep_return_(num_envs, 0.0),
      ep_length_(num_envs, 0) {
  features_ = venv_.observation_size();
  action_space_ = venv_.env(0).action_space();
  obs_window_ = ObservationWindow(num_envs, window, features_);
  normalizer_ = envs::RunningNormalizer(features_);
  const size_t per_step = static_cast<size_t>(num_envs) * window * features_;
  peek_w_.resize(per_step);
  peek_m_.resize(static_cast<size_t>(num_envs) * window);
}

void RolloutCollector::reset() { venv_.reset(); }

void RolloutCollector::enable_reward_scaling(double gamma) {
  reward_scaling_ = true;
  reward_gamma_ = gamma;
  discounted_.assign(num_envs_, 0.0);
  scratch_g_.assign(num_envs_, 0.0f);
}

models::PolicyValue RolloutCollector::forward(models::ActorCriticImpl& model, const torch::Device& device,
                                              float* windows, float* masks, int64_t rows) const {
  const torch::Tensor x = torch::from_blob(windows, {rows, window_, features_}).to(device);
  const torch::Tensor m = torch::from_blob(masks, {rows, window_}).to(device);
  return model.forward_policy_value(x, m);
}

models::PolicyValue RolloutCollector::forward_carried(models::ActorCriticImpl& model,
                                                      const torch::Device& device, float* obs, float* states,
                                                      int64_t rows, float* next) const {
  const torch::Tensor x = torch::from_blob(obs, {rows, features_}).to(device);
  const torch::Tensor h = torch::from_blob(states, {rows, state_size_}).to(device);
  const models::CarriedStep step = model.forward_step_policy_value(x, h);
  if (next != nullptr) {
    const torch::Tensor n = step.state.to(torch::kCPU).to(torch::kFloat).contiguous();
    std::copy(n.data_ptr<float>(), n.data_ptr<float>() + rows * state_size_, next);
  }
  return {step.out.logits, step.out.value};
}

void RolloutCollector::prepare(const float* raw, float* out, int rows, bool update_stats) {
  if (normalize_) {
    if (update_stats) normalizer_.update(raw, rows);
    normalizer_.normalize(raw, out, rows);
  } else {
    std::copy(raw, raw + static_cast<size_t>(rows) * features_, out);
  }
}

void RolloutCollector::peek_values(models::ActorCriticImpl& model, const torch::Device& device,
                                   const std::vector<int>& envs_to_peek,
                                   const std::function<const float*(int)>& obs, float* values_out) {
  const int m = static_cast<int>(envs_to_peek.size());
  const size_t wf = static_cast<size_t>(window_) * features_;
  std::vector<float> normalised(features_);
  const auto s = static_cast<size_t>(state_size_);
  for (int j = 0; j < m; ++j) {
    const int i = envs_to_peek[j];
    prepare(obs(i), normalised.data(), 1, /*update_stats=*/false);
    obs_window_.peek(i, normalised.data(), peek_w_.data() + j * wf,
                     peek_m_.data() + static_cast<size_t>(j) * window_);
    if (s > 0)  // the state the env's next step starts from
      std::copy(carried_.begin() + i * s, carried_.begin() + (i + 1) * s, peek_s_.begin() + j * s);
  }
  // Carried memory reads windows of one observation: peek_w_ holds the observations.
  const torch::Tensor v = (s > 0 ? forward_carried(model, device, peek_w_.data(), peek_s_.data(), m, nullptr)
                                 : forward(model, device, peek_w_.data(), peek_m_.data(), m))
                              .value.to(torch::kCPU)
                              .contiguous();
  std::copy(v.data_ptr<float>(), v.data_ptr<float>() + m, values_out);
}

void RolloutCollector::act(int64_t t, const models::PolicyValue& policy, const torch::Tensor& log_std,
                           Rng& rng, Rollout& out, float* logp) {
  const int n = num_envs_;
  const torch::Tensor out_cpu = policy.logits.to(torch::kCPU).to(torch::kFloat).contiguous();
  if (!log_std.defined()) {
    const torch::Tensor probs = torch::softmax(out_cpu, -1).contiguous();
    const float* p = probs.data_ptr<float>();
    const int64_t a = probs.size(1);
    act_.resize(n);
    sample_actions(p, n, a, rng, act_.data());
    for (int i = 0; i < n; ++i) {
      out.actions[t * n + i] = act_[i];
      logp[i] = std::log(std::max(p[i * a + act_[i]], 1e-30f));
    }
    venv_.step(act_.data());
    return;
  }
  // A diagonal Gaussian: a = mean + std * z and its log-density; the env
  // steps with a clipped to its bounds (Stable-Baselines3's rule).
  const int64_t a = out.action_size;
  const torch::Tensor ls = log_std.to(torch::kCPU).to(torch::kDouble).contiguous();
  float* values = out.action_values.data() + static_cast<size_t>(t) * n * a;
  sample_gaussian(out_cpu.data_ptr<float>(), ls.data_ptr<double>(), n, a, rng, values, logp);
  const envs::ActionSpace& space = action_space_;
  applied_.resize(static_cast<size_t>(n) * a);
  for (int i = 0; i < n; ++i)
    for (int64_t k = 0; k < a; ++k)
      applied_[i * a + k] = std::clamp(static_cast<double>(values[i * a + k]), space.low[k], space.high[k]);
  venv_.step(applied_.data());
}

bool RolloutCollector::record_step(int64_t t, const float* logp, Rollout& out,
                                   std::vector<int>& truncated_envs, const EpisodeEnd& on_episode_end) {
  const int n = num_envs_;
  bool first_env_ended = false;
  if (reward_scaling_) {
    for (int i = 0; i < n; ++i) {
      discounted_[i] = discounted_[i] * reward_gamma_ + venv_.rewards()[i];
      scratch_g_[i] = static_cast<float>(discounted_[i]);
    }
    return_stats_.update(scratch_g_.data(), n);
  }
  const double reward_scale = reward_scaling_ ? 1.0 / std::sqrt(return_stats_.var()[0] + 1e-8) : 1.0;
  for (int i = 0; i < n; ++i) {
    const int64_t k = t * n + i;
    out.logp[k] = logp[i];
    const float raw = venv_.rewards()[i];
    out.rewards[k] = reward_scaling_ ? static_cast<float>(std::clamp(raw * reward_scale, -10.0, 10.0)) : raw;
    out.terminated[k] = venv_.terminated(i);
    out.ended[k] = venv_.ended(i);
    out.next_values[k] = 0.0f;
    ep_return_[i] += raw;
    ep_length_[i] += 1;
    if (out.ended[k]) {
      if (venv_.truncated(i) && !venv_.terminated(i)) truncated_envs.push_back(i);
      if (i == 0) first_env_ended = true;
      const double reward = ep_return_[i];
      const int64_t length = ep_length_[i];
      ep_return_[i] = 0.0;
      ep_length_[i] = 0;
      if (reward_scaling_) discounted_[i] = 0.0;
      on_episode_end(reward, length, venv_.final_regime(i));
    }
  }
  return first_env_ended;
}

void RolloutCollector::bootstrap(models::ActorCriticImpl& model, const torch::Device& device, int64_t t,
                                 Rollout& out) {
  const int n = num_envs_, f = features_;
  for (int64_t s = 0; s + 1 < t; ++s)
    for (int i = 0; i < n; ++i)
      if (!out.ended[s * n + i]) out.next_values[s * n + i] = out.values[(s + 1) * n + i];
  std::vector<int> all(n);
  std::vector<float> boot(n);
  for (int i = 0; i < n; ++i) all[i] = i;
  const float* obs = venv_.observations();
  peek_values(
      model, device, all, [obs, f](int i) { return obs + static_cast<size_t>(i) * f; }, boot.data());
  for (int i = 0; i < n; ++i)
    if (!out.ended[(t - 1) * n + i]) out.next_values[(t - 1) * n + i] = boot[i];
}

void RolloutCollector::collect(models::ActorCriticImpl& model, const torch::Device& device, int64_t max_steps,
                               bool until_first_env_ends, Rng& rng, Rollout& out,
                               const EpisodeEnd& on_episode_end) {
  torch::NoGradGuard no_grad;
  model.eval();  // act without dropout; updates run in training mode
  const int n = num_envs_, f = features_, w = window_;
  const size_t per_step = static_cast<size_t>(n) * w * f;
  out.num_envs = n;
  out.window = w;
  out.features = f;
  const int64_t state_size = model.state_size();
  if (state_size > 0) begin_carried(state_size, w);
  out.state_size = state_size;
  out.initial_state = carried_;
  out.action_size = model.spec().continuous ? model.spec().num_actions : 0;
  out.resize(max_steps);
  std::vector<float> norm(static_cast<size_t>(n) * f), boot(n), logp(n);
  std::vector<int> truncated_envs;
  int64_t t = 0;
  for (; t < max_steps; ++t) {
    prepare(venv_.observations(), norm.data(), n, /*update_stats=*/true);
    obs_window_.push_all(norm.data());
    float* wslot = out.windows.data() + t * per_step;
    float* mslot = out.masks.data() + static_cast<size_t>(t) * n * w;
    std::copy(obs_window_.data(), obs_window_.data() + per_step, wslot);
    std::copy(obs_window_.mask(), obs_window_.mask() + static_cast<size_t>(n) * w, mslot);
    models::PolicyValue policy;
    if (state_size > 0) {
      for (int i = 0; i < n; ++i) out.starts[t * n + i] = fresh_[i] ? 1.0f : 0.0f;
      std::fill(fresh_.begin(), fresh_.end(), uint8_t{0});
      policy = forward_carried(model, device, wslot, carried_.data(), n, carried_.data());
    } else {
      policy = forward(model, device, wslot, mslot, n);
    }
    const torch::Tensor v = policy.value.to(torch::kCPU).contiguous();
    std::copy(v.data_ptr<float>(), v.data_ptr<float>() + n, out.values.begin() + t * n);
    act(t, policy, model.log_std(), rng, out, logp.data());
    env_steps_ += n;
    truncated_envs.clear();
    const bool first_env_ended = record_step(t, logp.data(), out, truncated_envs, on_episode_end);
    if (!truncated_envs.empty()) {
      // Bootstrap truncated episodes from V(final observation), never terminated ones.
      peek_values(
          model, device, truncated_envs, [this](int i) { return venv_.final_observation(i); }, boot.data());
      for (size_t j = 0; j < truncated_envs.size(); ++j) out.next_values[t * n + truncated_envs[j]] = boot[j];
    }
    for (int i = 0; i < n; ++i)
      if (venv_.ended(i)) {
        obs_window_.reset(i);  // the next push is the new episode's first observation
        if (state_size > 0) {  // and the next step starts from a zero state
          std::fill(carried_.begin() + i * state_size, carried_.begin() + (i + 1) * state_size, 0.0f);
          fresh_[i] = 1;
        }
      }
    if (until_first_env_ends && first_env_ended) {
      ++t;
      break;
    }
  }
  out.steps = t;
  bootstrap(model, device, t, out);
  model.train();
}

void RolloutCollector::begin_carried(int64_t state_size, int window) {
  if (window != 1) throw std::logic_error("carried memory collects windows of one observation");
  if (state_size_ == state_size && carried_.size() == static_cast<size_t>(num_envs_ * state_size)) return;
  if (state_size_ != 0 || !carried_.empty())
    throw std::invalid_argument("the carried states hold " + std::to_string(carried_.size()) +
                                " values, the model's " + std::to_string(num_envs_ * state_size));
  state_size_ = state_size;  // the first collection: every env at an episode's start
  carried_.assign(static_cast<size_t>(num_envs_ * state_size), 0.0f);
  fresh_.assign(num_envs_, 1);
  peek_s_.resize(carried_.size());
}

RolloutCollector::State RolloutCollector::state() const {
  State s;
  s.carried = carried_;
  s.fresh = fresh_;
  s.env_steps = env_steps_;
  s.normalizer = normalizer_;
  s.window_data = obs_window_.data_vector();
  s.window_mask = obs_window_.mask_vector();
  s.envs = venv_.states();
  const float* o = venv_.observations();
  s.observations.assign(o, o + static_cast<size_t>(num_envs_) * features_);
  s.episode_returns = ep_return_;
  s.episode_lengths = ep_length_;
  s.reward_scaling = reward_scaling_;
  s.return_stats = return_stats_;
  s.discounted_returns = discounted_;
  return s;
}

void RolloutCollector::set_state(const State& s) {
  if (static_cast<int>(s.episode_returns.size()) != num_envs_ ||
      static_cast<int>(s.episode_lengths.size()) != num_envs_)
    throw std::invalid_argument("episode accumulators do not match the number of envs");
  if (s.fresh.size() != (s.carried.empty() ? 0 : static_cast<size_t>(num_envs_)))
    throw std::invalid_argument("carried states do not match the number of envs");
  carried_ = s.carried;
  fresh_ = s.fresh;
  state_size_ = carried_.empty() ? 0 : static_cast<int64_t>(carried_.size()) / num_envs_;
  peek_s_.resize(carried_.size());
  env_steps_ = s.env_steps;
  normalizer_ = s.normalizer;
  obs_window_.set(s.window_data, s.window_mask);
  venv_.set_states(s.envs, s.observations);
  ep_return_ = s.episode_returns;
  ep_length_ = s.episode_lengths;
  if (s.reward_scaling != reward_scaling_)
    throw std::invalid_argument(
        std::string("the checkpoint was saved ") + (s.reward_scaling ? "with" : "without") +
        " reward scaling, the run is configured " + (reward_scaling_ ? "with" : "without"));
  if (reward_scaling_) {
    if (static_cast<int>(s.discounted_returns.size()) != num_envs_ || s.return_stats.size() != 1)
      throw std::invalid_argument("reward scaling state does not match the number of envs");
    return_stats_ = s.return_stats;
    discounted_ = s.discounted_returns;
  }
}

double compute_advantages(Rollout& r, double gamma, double lambda, bool normalize) {
  const int64_t rows = r.rows();
  r.advantages.resize(rows);
  r.returns.resize(rows);
  gae(r.steps, r.num_envs, gamma, lambda, r.rewards.data(), r.values.data(), r.next_values.data(),
      r.terminated.data(), r.ended.data(), r.advantages.data(), r.returns.data());
  const double explained = explained_variance(r.returns.data(), r.values.data(), rows);
  if (normalize) zscore(r.advantages.data(), rows);
  return explained;
}

}  // namespace exac::rl
