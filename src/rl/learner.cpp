#include "src/rl/learner.hpp"

#include <torch/torch.h>

#include <cmath>
#include <limits>
#include <numeric>

#include "src/rl/seeds.hpp"

namespace exac::rl {

Learner::Learner(const io::Config& config, const models::ModelSpec& spec, const torch::Device& device)
    : cfg_(config),
      algorithm_(io::algorithm_of(config.train)),
      device_(device),
      dropout_seed_(static_cast<uint64_t>(config.train.seed) ^ kDropoutStream),
      scaler_(config.train.amp && device.is_cuda()) {
  model_ = models::make_model(spec);
  model_->to(device_);
  model_->train();
  dropout_generator_ = at::detail::createCPUGenerator(dropout_seed_);
  if (!device_.is_cuda()) model_->set_generator(dropout_generator_);  // CUDA dropout uses CUDA's generator
  optimizer_ =
      std::make_unique<torch::optim::Adam>(model_->parameters(), torch::optim::AdamOptions(cfg_.train.lr));
  rebuild_replicas();
}

void Learner::adopt(std::shared_ptr<models::ActorCriticImpl> model) {
  model_ = std::move(model);
  model_->to(device_);
  model_->train();
  optimizer_ =
      std::make_unique<torch::optim::Adam>(model_->parameters(), torch::optim::AdamOptions(cfg_.train.lr));
}

void Learner::set_learning_rate(double lr) {
  for (auto& group : optimizer_->param_groups())
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
}

void Learner::rebuild_replicas() {
  replicas_.build(*model_, cfg_.train.update_threads - 1, dropout_seed_, device_);
}

bool Learner::switching() const {
  return model_->switchable_modes().size() == 2 && model_->mode() != models::PathMode::kDual;
}

models::PathMode Learner::inactive_mode() const {
  const auto modes = model_->switchable_modes();
  return modes[0] == model_->mode() ? modes[1] : modes[0];
}

LossTerms Learner::backward_part(models::ActorCriticImpl& net, const Minibatch& batch, bool with_inactive,
                                 models::PathMode inactive, double weight) {
  const double vc = cfg_.train.value_coef, ec = cfg_.train.entropy_coef;
  torch::Tensor loss;
  LossTerms active;
  {
    AutocastScope autocast(cfg_.train.amp, device_);
    const LossSettings settings{algorithm_ == io::Algorithm::kPpo, cfg_.train.clip_value,
                                cfg_.train.clip_eps};
    active = loss_terms(batch.forward(net, cfg_.train.bptt), net.log_std(), batch, settings);
    loss = weighted_loss(active, vc, ec);
    // The inactive path learns from every rollout too, off-policy: one pass
    // (the first epoch) of the clipped surrogate against the acting path's
    // probabilities, i.e. clipped importance weights, so switching to it can help.
    if (with_inactive) {
      const LossSettings off_policy{true, cfg_.train.clip_value, cfg_.train.clip_eps};
      const LossTerms t =
          loss_terms(batch.forward_mode(net, cfg_.train.bptt, inactive), net.log_std(), batch, off_policy);
      loss = loss + t.policy + vc * t.value - ec * t.entropy;
    }
  }
  loss = scaler_.scale_loss(loss * weight);
  loss.backward();
  return {active.policy.detach() * weight, active.value.detach() * weight, active.entropy.detach() * weight,
          active.approx_kl * weight, active.clipfrac * weight};
}

double Learner::apply_step() {
  const double max_norm =
      cfg_.train.max_grad_norm > 0 ? cfg_.train.max_grad_norm : std::numeric_limits<double>::infinity();
  if (scaler_.enabled() && !scaler_.unscale(model_->parameters())) {
    optimizer_->zero_grad();  // an inf or NaN gradient: skip the step
    return std::numeric_limits<double>::quiet_NaN();
  }
  const double grad_norm = torch::nn::utils::clip_grad_norm_(model_->parameters(), max_norm);
  optimizer_->step();
  return grad_norm;
}

UpdateRecord Learner::update(Rollout& rollout, Rng& rng) {
  const Minibatch all = rollout.tensors(device_);
  const int64_t rows = all.units();  // transitions, or (carried memory) whole env sequences
  const bool ppo = algorithm_ == io::Algorithm::kPpo;
  const int64_t epochs = ppo ? cfg_.train.ppo_epochs : 1;
  const int64_t batches = ppo ? std::min<int64_t>(cfg_.train.ppo_minibatches, rows) : 1;
  const bool train_inactive = switching();
  const models::PathMode inactive = train_inactive ? inactive_mode() : models::PathMode::kNone;
  UpdateRecord rec;
  int64_t count = 0;
  std::vector<int64_t> order(rows);
  std::iota(order.begin(), order.end(), 0);
  for (int64_t epoch = 0; epoch < epochs; ++epoch) {
    if (batches > 1) shuffle_rows(order, rng);
    for (int64_t b = 0; b < batches; ++b) {
      const int64_t lo = b * rows / batches, hi = (b + 1) * rows / batches;
      const Minibatch batch =
          batches > 1 ? all.select(torch::from_blob(order.data() + lo, {hi - lo}, torch::kInt64).to(device_))
                      : all;
      const bool with_inactive = train_inactive && epoch == 0;
      const int64_t parts = std::min<int64_t>(1 + static_cast<int64_t>(replicas_.size()), hi - lo);
      optimizer_->zero_grad();
      std::vector<LossTerms> terms(parts);
      replicas_.run(*model_, parts, hi - lo, static_cast<int>(cfg_.train.threads),
                    [&](int64_t k, models::ActorCriticImpl& net, int64_t from, int64_t to) {
                      terms[k] = backward_part(net, batch.slice(from, to - from), with_inactive, inactive,
                                               static_cast<double>(to - from) / static_cast<double>(hi - lo));
                    });
      const double grad_norm = apply_step();
      if (!replicas_.empty()) replicas_.sync_from(*model_);
      for (const auto& t : terms) {
        rec.policy_loss += t.policy.item<double>();
        rec.value_loss += t.value.item<double>();
        rec.entropy += t.entropy.item<double>();
        rec.approx_kl += t.approx_kl.item<double>();
        rec.clipfrac += t.clipfrac.item<double>();
      }
      rec.grad_norm += grad_norm;
      ++count;
    }
  }
  rec.policy_loss /= count;
  rec.value_loss /= count;
  rec.entropy /= count;
  rec.approx_kl /= count;  // the mean over minibatches, as SB3 logs it
  rec.clipfrac /= count;
  rec.grad_norm /= count;
  rec.loss_scale = scaler_.enabled() ? scaler_.scale() : std::numeric_limits<double>::quiet_NaN();
  return rec;
}

}  // namespace exac::rl
