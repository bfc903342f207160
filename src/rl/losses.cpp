#include "src/rl/losses.hpp"

#include <torch/torch.h>

#include <cmath>

namespace exac::rl {

torch::Tensor entropy(const torch::Tensor& logp) { return -(logp.exp() * logp).sum(-1).mean(); }

torch::Tensor gaussian_log_prob(const torch::Tensor& mean, const torch::Tensor& log_std,
                                const torch::Tensor& actions) {
  const double half_log_2pi = 0.5 * std::log(2.0 * M_PI);
  const torch::Tensor z = (actions - mean) * (-log_std).exp();
  return (-0.5 * z.pow(2) - log_std - half_log_2pi).sum(-1);
}

torch::Tensor gaussian_entropy(const torch::Tensor& log_std) {
  return (log_std + 0.5 * (1.0 + std::log(2.0 * M_PI))).sum();
}

torch::Tensor policy_gradient_loss(const torch::Tensor& logp_a, const torch::Tensor& advantages) {
  return -(logp_a * advantages).mean();
}

torch::Tensor clipped_surrogate_loss(const torch::Tensor& logp_a, const torch::Tensor& old_logp,
                                     const torch::Tensor& advantages, double eps) {
  const torch::Tensor ratio = (logp_a - old_logp).exp();
  return -torch::min(ratio * advantages, ratio.clamp(1.0 - eps, 1.0 + eps) * advantages).mean();
}

torch::Tensor value_loss(const torch::Tensor& value, const torch::Tensor& returns) {
  return (returns - value).pow(2).mean();
}

torch::Tensor clipped_value_loss(const torch::Tensor& value, const torch::Tensor& old_value,
                                 const torch::Tensor& returns, double eps) {
  const torch::Tensor v_clip = old_value + (value - old_value).clamp(-eps, eps);
  return torch::max((returns - value).pow(2), (returns - v_clip).pow(2)).mean();
}

LossTerms loss_terms(const models::PolicyOutput& out, const torch::Tensor& log_std, const Minibatch& batch,
                     const LossSettings& s) {
  const torch::Tensor value = out.value.to(torch::kFloat);
  torch::Tensor logp_a;
  LossTerms t;
  if (log_std.defined()) {
    const torch::Tensor ls = log_std.to(torch::kFloat);
    logp_a = gaussian_log_prob(out.logits.to(torch::kFloat), ls, batch.actions);
    t.entropy = gaussian_entropy(ls);
  } else {
    const torch::Tensor logp = torch::log_softmax(out.logits.to(torch::kFloat), -1);
    logp_a = logp.gather(1, batch.actions).squeeze(1);
    t.entropy = entropy(logp);
  }
  t.policy = s.clipped ? clipped_surrogate_loss(logp_a, batch.logp, batch.advantages, s.clip_eps)
                       : policy_gradient_loss(logp_a, batch.advantages);
  t.value = s.clipped && s.clip_value ? clipped_value_loss(value, batch.values, batch.returns, s.clip_eps)
                                      : value_loss(value, batch.returns);
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor log_ratio = logp_a.detach() - batch.logp;
    const torch::Tensor ratio = log_ratio.exp();
    t.approx_kl = ((ratio - 1) - log_ratio).mean();
    t.clipfrac = ((ratio - 1).abs() > s.clip_eps).to(torch::kFloat).mean();
  }
  return t;
}

torch::Tensor weighted_loss(const LossTerms& t, double value_coef, double entropy_coef) {
  return t.policy + value_coef * t.value - entropy_coef * t.entropy;
}

}  // namespace exac::rl
