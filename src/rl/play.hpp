#pragma once
// Internal: play whole episodes with a policy (greedy or sampled), batched.
// Includes LibTorch.
#include <torch/types.h>

#include <cstdint>
#include <functional>
#include <vector>

#include "envs/registry.hpp"
#include "envs/vector_env.hpp"
#include "models/actor_critic.hpp"
#include "src/rl/returns.hpp"

namespace exac::rl {

// Any policy: window [B, T, F], mask [B, T] -> logits [B, A] and the
// critic's value [B] (an undefined tensor where there is none to report).
// A policy with carried memory also takes each row's state [B, S] (zero at
// an episode's start) and returns the next; others get and leave it undefined.
struct PolicyStep {
  torch::Tensor logits, value;
  torch::Tensor state;    // carried memory: the next state [B, S]
  torch::Tensor log_std;  // continuous actions: [A], logits being the Gaussian's mean
};
using PolicyFn = std::function<PolicyStep(const torch::Tensor& window, const torch::Tensor& mask,
                                          const torch::Tensor& state)>;

// One step of play_episodes as an observer sees it (exac explain records it),
// after the actions are chosen and before the environments step.
struct StepView {
  int64_t first_episode;             // the episode of row 0
  int64_t max_episode_steps;         // the environments' time limit
  const std::vector<uint8_t>& done;  // rows whose episode has ended (they are not stepped)
  const float* raw;                  // [B, F] observations as the environments emitted them
  const float* obs;                  // [B, F] as the policy saw them (normalised)
  const torch::Tensor& window;       // [B, T, F] and [B, T]: the policy's input
  const torch::Tensor& mask;
  const int* actions;           // [B] chosen (discrete actions; null for continuous ones)
  const double* action_values;  // [B, A] chosen, as applied (continuous actions; null for discrete ones)
  const std::vector<std::unique_ptr<envs::Env>>& envs;  // [B] in the state that gave raw (ground truth)
};
using StepFn = std::function<void(const StepView&)>;

// Which episodes play_episodes plays and how: greedy on the CPU on one
// thread unless a setter says otherwise, as LibTorch's options objects read:
// PlayOptions(100, seed).sampled(seed ^ kSamplingStream).parallel(2).
struct PlayOptions {
  PlayOptions(int64_t episodes, uint64_t seed) : episodes(episodes), seed(seed) {}
  // Sample actions from the policy, with a generator seeded sampler_seed
  // (greedy: the argmax, or a continuous policy's mean, clipped to the bounds).
  PlayOptions& sampled(uint64_t sampler_seed) {
    sample = true;
    sample_seed = sampler_seed;
    return *this;
  }
  PlayOptions& on(const torch::Device& d) {
    device = d;
    return *this;
  }
  // on_step sees every step (StepView), from one thread at a time.
  PlayOptions& observe(StepFn fn) {
    on_step = std::move(fn);
    return *this;
  }
  // Greedy chunks run on up to n threads (the policy must then be safe to call concurrently).
  PlayOptions& parallel(int64_t n) {
    threads = n;
    return *this;
  }
  // traces[i] gets episode i's values and rewards (the policy must give values).
  PlayOptions& trace(std::vector<ValueTrace>* t) {
    traces = t;
    return *this;
  }

  int64_t episodes;
  uint64_t seed;  // episode i is seeded seed + i
  bool sample = false;
  uint64_t sample_seed = 0;
  torch::Device device = torch::kCPU;
  StepFn on_step;
  int64_t threads = 1;
  std::vector<ValueTrace>* traces = nullptr;
};

// Plays options.episodes episodes; normalizer (may be null) is applied
// frozen; the policy sees windows of window_length observations (and, with
// state_size > 0, each episode's carried state, zero at its start). Returns the
// reward of each episode, in order. With traces, traces[i] also gets the
// value of episode i's final window where the time limit ended it (one more
// forward, never an env step). Episodes are played in chunks of 256 at once;
// greedy chunks run on up to options.threads threads (on_step is called from
// one thread at a time, each chunk with its first_episode), with the same
// results as on one.
std::vector<double> play_episodes(const PolicyFn& policy, int64_t window_length, int64_t num_actions,
                                  const envs::RunningNormalizer* normalizer, const envs::EnvSettings& env,
                                  const PlayOptions& options, int64_t state_size = 0);
// A model's policy for play_episodes: forward_logits (or, with values,
// forward_policy_value), or carried memory's forward_step.
PolicyFn model_policy(models::ActorCriticImpl& model, bool values);

// The same with a model, in eval mode and InferenceMode. Safe to call from
// several threads on distinct models.
std::vector<double> play_episodes(models::ActorCriticImpl& model, const envs::RunningNormalizer* normalizer,
                                  const envs::EnvSettings& env, const PlayOptions& options);

// Samples one action per row of probs [B, A] (CPU, contiguous float) with u ~ U[0,1).
void sample_actions(const float* probs, int64_t rows, int64_t actions, Rng& rng, int* out);
// A diagonal Gaussian per row: values[r, k] = mean[r, k] + exp(log_std[k]) z,
// z ~ N(0, 1) drawn row by row, and logp[r] the log-density of the row's
// values (summed over the A values, computed in double).
void sample_gaussian(const float* mean, const double* log_std, int64_t rows, int64_t values, Rng& rng,
                     float* out, float* logp);

}  // namespace exac::rl
