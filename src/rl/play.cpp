#include "src/rl/play.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <stdexcept>

#include "src/common/parallel.hpp"
#include "src/rl/window.hpp"

namespace exac::rl {

void sample_actions(const float* probs, int64_t rows, int64_t actions, Rng& rng, int* out) {
  for (int64_t r = 0; r < rows; ++r) {
    const double u = rng.uniform();
    double cum = 0.0;
    int a = static_cast<int>(actions - 1);
    for (int64_t k = 0; k < actions; ++k) {
      cum += probs[r * actions + k];
      if (u < cum) {
        a = static_cast<int>(k);
        break;
      }
    }
    out[r] = a;
  }
}

void sample_gaussian(const float* mean, const double* log_std, int64_t rows, int64_t a, Rng& rng, float* out,
                     float* logp) {
  const double half_log_2pi = 0.5 * std::log(2.0 * M_PI);
  for (int64_t r = 0; r < rows; ++r) {
    double lp = 0.0;
    for (int64_t k = 0; k < a; ++k) {
      const double mu = mean[r * a + k];
      const auto v = static_cast<float>(mu + std::exp(log_std[k]) * rng.normal());
      out[r * a + k] = v;
      const double z = (static_cast<double>(v) - mu) * std::exp(-log_std[k]);
      lp += -0.5 * z * z - log_std[k] - half_log_2pi;
    }
    logp[r] = static_cast<float>(lp);
  }
}

PolicyFn model_policy(models::ActorCriticImpl& model, bool values) {
  if (model.state_size() > 0)
    return [&model](const torch::Tensor& x, const torch::Tensor&, const torch::Tensor& state) {
      models::CarriedStep step = model.forward_step_policy_value(x.select(1, x.size(1) - 1), state);
      return PolicyStep{step.out.logits, step.out.value, step.state, model.log_std()};
    };
  return [&model, values](const torch::Tensor& x, const torch::Tensor& m, const torch::Tensor&) {
    if (!values) return PolicyStep{model.forward_logits(x, m), {}, {}, model.log_std()};
    auto out = model.forward_policy_value(x, m);
    return PolicyStep{out.logits, out.value, {}, model.log_std()};
  };
}

std::vector<double> play_episodes(models::ActorCriticImpl& model, const envs::RunningNormalizer* normalizer,
                                  const envs::EnvSettings& env, const PlayOptions& options) {
  std::vector<ValueTrace>* traces = options.traces;
  const bool was_training = model.is_training();
  model.eval();
  c10::InferenceMode inference;
  // Without traces only the actions matter: the model may skip its critic.
  auto rewards = play_episodes(model_policy(model, traces != nullptr), model.window_length(),
                               model.spec().num_actions, normalizer, env, options, model.state_size());
  if (was_training) model.train();
  return rewards;
}

namespace {

constexpr int64_t kChunk = 256;  // episodes played side by side, in one batch

// One call of play_episodes: what its chunks share.
struct Play {
  const PolicyFn& policy;
  int64_t num_actions;
  const envs::RunningNormalizer* normalizer;
  const envs::EnvSettings& env;
  const PlayOptions& options;
  int t, f;                 // window length, observation size
  int64_t state_size;       // carried memory's state per episode (0: none)
  int64_t time_limit;       // the env's time_limit()
  envs::ActionSpace space;  // the env's
  std::vector<double>& rewards;
  Rng rng;                  // sampled actions (one generator: sampled chunks run in order)
  std::mutex observer;      // on_step is called from one thread at a time

  void play_chunk(int64_t first);
  // Continuous actions for b rows: the mean, or (sampled) mean + std * z, clipped to the bounds.
  void choose_values(const PolicyStep& out, double* values, int b);
};

void Play::choose_values(const PolicyStep& out, double* values, int b) {
  const int64_t a = space.n;
  const torch::Tensor mean = out.logits.to(torch::kCPU).to(torch::kDouble).contiguous();
  if (mean.dim() != 2 || mean.size(0) != b || mean.size(1) != a)
    throw std::logic_error("play_episodes: a continuous policy gives [B, " + std::to_string(a) + "] means");
  const double* mu = mean.data_ptr<double>();
  torch::Tensor sd;
  if (options.sample) {
    if (!out.log_std.defined()) throw std::logic_error("play_episodes: sampling needs the policy's log_std");
    sd = out.log_std.to(torch::kCPU).to(torch::kDouble).exp().contiguous();
  }
  for (int i = 0; i < b; ++i)
    for (int64_t k = 0; k < a; ++k) {
      double v = mu[i * a + k];
      if (options.sample) v += sd.data_ptr<double>()[k] * rng.normal();
      values[i * a + k] = std::clamp(v, space.low[k], space.high[k]);
    }
}

// The episodes first .. first + b - 1, each in its own env.
struct Chunk {
  int64_t first;
  int b;
  std::vector<std::unique_ptr<envs::Env>> pool;
  std::vector<float> raw, obs;  // [b, f]: as the envs emitted it, as the model sees it
  std::vector<uint8_t> done;
  std::vector<uint8_t> wants_bootstrap;  // truncated last step: V of its final window is next
  int pending = 0;                       // episodes waiting for their bootstrap value
  int active;                            // episodes not done
  ObservationWindow window;
  std::vector<int> actions;    // discrete actions
  std::vector<double> values;  // continuous actions [b, A], clipped to the bounds
  torch::Tensor state;  // carried memory: [b, S], one episode per row from its start

  Chunk(const Play& p, int64_t first_episode, int size)
      : first(first_episode),
        b(size),
        raw(static_cast<size_t>(size) * p.f),
        obs(raw.size()),
        done(size, 0),
        wants_bootstrap(size, 0),
        active(size),
        window(size, p.t, p.f),
        actions(size, 0),
        values(p.space.continuous ? static_cast<size_t>(size) * p.space.n : 0, 0.0) {
    pool.reserve(b);
    for (int i = 0; i < b; ++i) {
      pool.push_back(envs::make_env(p.env));
      pool.back()->reset(p.options.seed + static_cast<uint64_t>(first + i), raw.data() + static_cast<size_t>(i) * p.f);
    }
  }

  // Each step's V into its episode's trace, or as the bootstrap of an episode just truncated.
  void record_values(std::vector<ValueTrace>& traces, const torch::Tensor& values) {
    if (!values.defined()) throw std::logic_error("play_episodes: value traces need a policy with values");
    const torch::Tensor v = values.reshape({b}).to(torch::kCPU).to(torch::kFloat).contiguous();
    const float* value = v.data_ptr<float>();
    for (int i = 0; i < b; ++i) {
      ValueTrace& tr = traces[first + i];
      if (wants_bootstrap[i]) {
        tr.bootstrap = value[i];
        wants_bootstrap[i] = 0;
        --pending;
      } else if (!done[i]) {
        tr.values.push_back(value[i]);
      }
    }
  }

  // Steps every env not done with its action; rewards and traces as they come.
  void step_envs(const Play& p) {
    std::vector<ValueTrace>* traces = p.options.traces;
    for (int i = 0; i < b; ++i) {
      if (done[i]) continue;
      float* next = raw.data() + static_cast<size_t>(i) * p.f;
      const auto r = p.space.continuous
                         ? pool[i]->step(values.data() + static_cast<size_t>(i) * p.space.n, next)
                         : pool[i]->step(actions[i], next);
      p.rewards[first + i] += r.reward;
      if (traces != nullptr) (*traces)[first + i].rewards.push_back(static_cast<float>(r.reward));
      if (r.terminated || r.truncated) {
        done[i] = 1;
        --active;
        if (traces != nullptr && !r.terminated) {
          (*traces)[first + i].truncated = true;
          wants_bootstrap[i] = 1;
          ++pending;
        }
      }
    }
  }
};

void Play::play_chunk(int64_t first) {
  Chunk c(*this, first, static_cast<int>(std::min(kChunk, options.episodes - first)));
  const int b = c.b;
  const torch::Device& device = options.device;
  if (state_size > 0) c.state = torch::zeros({b, state_size}, torch::TensorOptions().device(device));
  while (c.active > 0 || c.pending > 0) {
    if (normalizer != nullptr)
      normalizer->normalize(c.raw.data(), c.obs.data(), b);
    else
      c.obs = c.raw;
    c.window.push_all(c.obs.data());
    const torch::Tensor x = torch::from_blob(const_cast<float*>(c.window.data()), {b, t, f}).to(device);
    const torch::Tensor m = torch::from_blob(const_cast<float*>(c.window.mask()), {b, t}).to(device);
    const PolicyStep out = policy(x, m, c.state);
    if (state_size > 0) c.state = out.state;
    if (options.traces != nullptr) {
      c.record_values(*options.traces, out.value);
      if (c.active == 0) break;  // only bootstraps were left
    }
    if (space.continuous) {
      choose_values(out, c.values.data(), b);
    } else if (options.sample) {
      const torch::Tensor probs = torch::softmax(out.logits, -1).to(torch::kCPU).contiguous();
      sample_actions(probs.data_ptr<float>(), b, num_actions, rng, c.actions.data());
    } else {
      const torch::Tensor best = out.logits.argmax(-1).to(torch::kCPU).to(torch::kInt32).contiguous();
      std::copy(best.data_ptr<int>(), best.data_ptr<int>() + b, c.actions.begin());
    }
    if (options.on_step) {
      std::lock_guard<std::mutex> lock(observer);
      options.on_step(StepView{first, time_limit, c.done, c.raw.data(), c.obs.data(), x, m,
                               space.continuous ? nullptr : c.actions.data(),
                               space.continuous ? c.values.data() : nullptr, c.pool});
    }
    c.step_envs(*this);
  }
}

}  // namespace

std::vector<double> play_episodes(const PolicyFn& policy, int64_t window_length, int64_t num_actions,
                                  const envs::RunningNormalizer* normalizer, const envs::EnvSettings& env,
                                  const PlayOptions& options, int64_t state_size) {
  const int64_t episodes = options.episodes;
  std::vector<double> rewards(episodes, 0.0);
  if (options.traces != nullptr) options.traces->assign(episodes, ValueTrace{});
  Play play{policy,
            num_actions,
            normalizer,
            env,
            options,
            static_cast<int>(window_length),
            envs::observation_size(env),
            state_size,
            envs::make_env(env)->time_limit(),
            envs::action_space(env),
            rewards,
            Rng(options.sample_seed),
            {}};
  const int64_t chunks = (episodes + kChunk - 1) / kChunk;
  // Greedy chunks are independent (and the same chunks either way), so they
  // may run on several threads; sampled ones share one generator, in order.
  const bool one_lane = options.sample || !options.device.is_cpu();
  const int64_t lanes = one_lane ? 1 : std::max<int64_t>(1, std::min(options.threads, chunks));
  if (lanes == 1) {
    for (int64_t c = 0; c < chunks; ++c) play.play_chunk(c * kChunk);
  } else {
    // Grad and inference modes are per thread: the workers take the caller's.
    const bool grad = torch::GradMode::is_enabled(), inference = c10::InferenceMode::is_enabled();
    run_parallel(lanes, [&](int64_t lane) {
      c10::InferenceMode inference_mode(inference);
      torch::AutoGradMode grad_mode(grad && !inference);
      for (int64_t c = lane; c < chunks; c += lanes) play.play_chunk(c * kChunk);
    });
  }
  return rewards;
}

}  // namespace exac::rl
