#pragma once
// Internal: play whole episodes with a model (greedy or sampled), batched.
#include <torch/types.h>

#include <cstdint>
#include <vector>

#include "envs/registry.hpp"
#include "envs/vector_env.hpp"
#include "models/actor_critic.hpp"

namespace exac::rl {

// Episode i is seeded seed + i; normalizer (may be null) is applied frozen;
// the model sees windows of model.window_length() observations.
// Returns the reward of each episode, in order. Safe to call from several
// threads on distinct models.
std::vector<double> play_episodes(models::ActorCriticImpl& model, const envs::RunningNormalizer* normalizer,
                                  const envs::EnvSettings& env, int64_t episodes, uint64_t seed, bool sample,
                                  uint64_t sample_seed, const torch::Device& device);

// Samples one action per row of probs [B, A] (CPU, contiguous float) with u ~ U[0,1).
void sample_actions(const float* probs, int64_t rows, int64_t actions, envs::Rng& rng, int* out);

}  // namespace exac::rl
