#pragma once
// Internal: the actor-critic losses as plain functions on tensors, each
// checked against a hand-worked example (tests/losses_test.cpp).
// Shapes: logp [B, A] log-probabilities, logp_a / old_logp / advantages /
// returns / value / old_value [B]. Each returns a scalar (the batch mean).
#include <torch/types.h>

#include "models/actor_critic.hpp"
#include "src/rl/rollout.hpp"

namespace exac::rl {

// Mean entropy of the action distributions: -sum_a pi(a) log pi(a).
torch::Tensor entropy(const torch::Tensor& logp);
// A diagonal Gaussian (continuous actions), mean [B, A], log_std [A]:
// log N(actions | mean, exp(log_std)^2) summed over the A values, [B], and
// its entropy, sum_a (log_std_a + (1 + log 2 pi) / 2), the same in every state.
torch::Tensor gaussian_log_prob(const torch::Tensor& mean, const torch::Tensor& log_std,
                                const torch::Tensor& actions);
torch::Tensor gaussian_entropy(const torch::Tensor& log_std);
// eq. 23: -mean(log pi(a_t|s_t) * A_t).
torch::Tensor policy_gradient_loss(const torch::Tensor& logp_a, const torch::Tensor& advantages);
// PPO's clipped surrogate: -mean(min(r A, clip(r, 1 - eps, 1 + eps) A)), r = exp(logp_a - old_logp).
torch::Tensor clipped_surrogate_loss(const torch::Tensor& logp_a, const torch::Tensor& old_logp,
                                     const torch::Tensor& advantages, double eps);
// eq. 24: mean((R_t - V(s_t))^2).
torch::Tensor value_loss(const torch::Tensor& value, const torch::Tensor& returns);
// PPO's value clipping: mean(max((R - V)^2, (R - V_clip)^2)), V_clip = V_old + clip(V - V_old, -eps, eps).
torch::Tensor clipped_value_loss(const torch::Tensor& value, const torch::Tensor& old_value,
                                 const torch::Tensor& returns, double eps);

struct LossTerms {
  torch::Tensor policy, value, entropy;  // scalars
  // Diagnostics, no gradient: KL(old || new) estimated as mean((r - 1) - log r)
  // and the share of transitions with |r - 1| > clip_eps, r the probability
  // ratio of the taken action (CleanRL's ppo.py and SB3's approx_kl, clip_fraction).
  torch::Tensor approx_kl, clipfrac;
};

struct LossSettings {
  bool clipped = false;     // the clipped surrogate (ppo, and any path that did not act) instead of eq. 23
  bool clip_value = false;  // with clipped: clip the value update too
  double clip_eps = 0.2;
};

// The three terms of one forward pass on a minibatch (computed in float32
// whatever autocast produced). log_std: the model's (ActorCriticImpl::log_std),
// defined for continuous actions, whose policy is then a Gaussian of mean
// out.logits and batch.actions the values sampled (before any clipping).
LossTerms loss_terms(const models::PolicyOutput& out, const torch::Tensor& log_std, const Minibatch& batch,
                     const LossSettings& settings);

// policy + value_coef * value - entropy_coef * entropy
torch::Tensor weighted_loss(const LossTerms& terms, double value_coef, double entropy_coef);

}  // namespace exac::rl
