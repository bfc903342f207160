#include "src/rl/play.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <mutex>
#include <stdexcept>

#include "src/common/parallel.hpp"

#include "src/rl/window.hpp"

namespace exac::rl {

void sample_actions(const float* probs, int64_t rows, int64_t actions, envs::Rng& rng, int* out) {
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

std::vector<double> play_episodes(models::ActorCriticImpl& model, const envs::RunningNormalizer* normalizer,
                                  const envs::EnvSettings& env, const PlayOptions& options) {
  std::vector<ValueTrace>* traces = options.traces;
  const bool was_training = model.is_training();
  model.eval();
  c10::InferenceMode inference;
  // Without traces only the actions matter: the model may skip its critic.
  auto policy = [&model, traces](const torch::Tensor& x, const torch::Tensor& m) {
    if (traces == nullptr) return PolicyStep{model.forward_logits(x, m), {}};
    auto out = model.forward_policy_value(x, m);
    return PolicyStep{out.logits, out.value};
  };
  auto rewards = play_episodes(policy, model.window_length(), model.spec().num_actions, normalizer, env, options);
  if (was_training) model.train();
  return rewards;
}

std::vector<double> play_episodes(const PolicyFn& policy, int64_t window_length, int64_t num_actions,
                                  const envs::RunningNormalizer* normalizer, const envs::EnvSettings& env,
                                  const PlayOptions& options) {
  const int64_t episodes = options.episodes;
  const uint64_t seed = options.seed;
  const bool sample = options.sample;
  const torch::Device& device = options.device;
  const StepFn& on_step = options.on_step;
  std::vector<ValueTrace>* traces = options.traces;
  constexpr int64_t kChunk = 256;
  std::vector<double> rewards(episodes, 0.0);
  if (traces != nullptr) traces->assign(episodes, ValueTrace{});
  envs::Rng rng(options.sample_seed);
  const int t = static_cast<int>(window_length);
  const int f = envs::observation_size(env);
  std::mutex observer;  // on_step is called from one thread at a time
  const int64_t time_limit = envs::CommonOptions::from(env).max_episode_steps;
  auto play_chunk = [&](int64_t first) {
    const int b = static_cast<int>(std::min(kChunk, episodes - first));
    std::vector<std::unique_ptr<envs::Env>> pool;
    pool.reserve(b);
    std::vector<float> raw(static_cast<size_t>(b) * f), obs(raw.size());
    std::vector<uint8_t> done(b, 0);
    std::vector<uint8_t> wants_bootstrap(b, 0);  // truncated last step: V of its final window is next
    int pending = 0;
    for (int i = 0; i < b; ++i) {
      pool.push_back(envs::make_env(env));
      pool.back()->reset(seed + static_cast<uint64_t>(first + i), raw.data() + static_cast<size_t>(i) * f);
    }
    ObservationWindow window(b, t, f);
    std::vector<int> actions(b, 0);
    int active = b;
    while (active > 0 || pending > 0) {
      if (normalizer != nullptr)
        normalizer->normalize(raw.data(), obs.data(), b);
      else
        obs = raw;
      window.push_all(obs.data());
      const torch::Tensor x = torch::from_blob(const_cast<float*>(window.data()), {b, t, f}).to(device);
      const torch::Tensor m = torch::from_blob(const_cast<float*>(window.mask()), {b, t}).to(device);
      const PolicyStep out = policy(x, m);
      const torch::Tensor& logits = out.logits;
      if (traces != nullptr) {
        if (!out.value.defined()) throw std::logic_error("play_episodes: value traces need a policy with values");
        const torch::Tensor v = out.value.reshape({b}).to(torch::kCPU).to(torch::kFloat).contiguous();
        const float* value = v.data_ptr<float>();
        for (int i = 0; i < b; ++i) {
          ValueTrace& tr = (*traces)[first + i];
          if (wants_bootstrap[i]) {
            tr.bootstrap = value[i];
            wants_bootstrap[i] = 0;
            --pending;
          } else if (!done[i]) {
            tr.values.push_back(value[i]);
          }
        }
        if (active == 0) break;  // only bootstraps were left
      }
      if (sample) {
        const torch::Tensor probs = torch::softmax(logits, -1).to(torch::kCPU).contiguous();
        sample_actions(probs.data_ptr<float>(), b, num_actions, rng, actions.data());
      } else {
        const torch::Tensor best = logits.argmax(-1).to(torch::kCPU).to(torch::kInt32).contiguous();
        std::copy(best.data_ptr<int>(), best.data_ptr<int>() + b, actions.begin());
      }
      if (on_step) {
        std::lock_guard<std::mutex> lock(observer);
        on_step(StepView{first, time_limit, done, raw.data(), obs.data(), x, m, actions.data(), pool});
      }
      for (int i = 0; i < b; ++i) {
        if (done[i]) continue;
        const auto r = pool[i]->step(actions[i], raw.data() + static_cast<size_t>(i) * f);
        rewards[first + i] += r.reward;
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
  const int64_t chunks = (episodes + kChunk - 1) / kChunk;
  // Greedy chunks are independent (and the same chunks either way), so they
  // may run on several threads; sampled ones share one generator, in order.
  const int64_t lanes = sample || !device.is_cpu() ? 1 : std::max<int64_t>(1, std::min(options.threads, chunks));
  if (lanes == 1) {
    for (int64_t c = 0; c < chunks; ++c) play_chunk(c * kChunk);
  } else {
    // Grad and inference modes are per thread: the workers take the caller's.
    const bool grad = torch::GradMode::is_enabled(), inference = c10::InferenceMode::is_enabled();
    run_parallel(lanes, [&](int64_t lane) {
      c10::InferenceMode inference_mode(inference);
      torch::AutoGradMode grad_mode(grad && !inference);
      for (int64_t c = lane; c < chunks; c += lanes) play_chunk(c * kChunk);
    });
  }
  return rewards;
}

}  // namespace exac::rl
