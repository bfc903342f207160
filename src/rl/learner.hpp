#pragma once
// Internal: what learns from a rollout: the model, Adam, the data-parallel
// replicas and the loss scale (Stable-Baselines3's `train()`). One update
// method for the three algorithms; Model-4's inactive path learns too.
// Includes LibTorch.
#include <ATen/core/Generator.h>
#include <torch/optim/adam.h>

#include <memory>
#include <string>

#include "models/actor_critic.hpp"
#include "src/io/config.hpp"
#include "src/rl/amp.hpp"
#include "src/rl/data_parallel.hpp"
#include "src/rl/losses.hpp"
#include "src/rl/records.hpp"
#include "src/rl/rollout.hpp"

namespace exac::rl {

class Learner {
 public:
  // A fresh model (initialised from LibTorch's global generator, which the
  // trainer seeds), its optimizer and replicas.
  Learner(const io::Config& config, const models::ModelSpec& spec, const torch::Device& device);
  // The same around a loaded model (resume); its optimizer state and
  // generators are restored afterwards by restore_training_state.
  void adopt(std::shared_ptr<models::ActorCriticImpl> model);
  // Replicas of the current model (its weights and mode), dropout generators reseeded.
  void rebuild_replicas();

  models::ActorCriticImpl& model() { return *model_; }
  const models::ActorCriticImpl& model() const { return *model_; }
  torch::optim::Adam& optimizer() { return *optimizer_; }
  const torch::optim::Adam& optimizer() const { return *optimizer_; }
  at::Generator& dropout_generator() { return dropout_generator_; }
  const at::Generator& dropout_generator() const { return dropout_generator_; }
  Replicas& replicas() { return replicas_; }
  const Replicas& replicas() const { return replicas_; }
  LossScaler& loss_scaler() { return scaler_; }
  const LossScaler& loss_scaler() const { return scaler_; }
  const torch::Device& device() const { return device_; }

  // The learning rate of every parameter group from now on (train.lr_anneal).
  void set_learning_rate(double lr);

  // Model-4 trains its inactive path while it switches between two modes.
  bool switching() const;
  models::PathMode inactive_mode() const;

  // episodic and a2c: one pass, the plain policy gradient (eq. 23); ppo:
  // ppo_epochs passes of ppo_minibatches shuffled minibatches (shuffled with
  // rng) and the clipped surrogate. Reads rollout.advantages and returns.
  // Fills the losses and the gradient norm of the record (means over steps).
  UpdateRecord update(Rollout& rollout, Rng& rng);

 private:
  // Forward and backward of one slice of a minibatch on net, the loss weighted
  // by the slice's share of the minibatch; returns the active path's terms
  // weighted likewise.
  LossTerms backward_part(models::ActorCriticImpl& net, const Minibatch& batch, bool with_inactive,
                          models::PathMode inactive, double weight);
  double apply_step();  // clips and steps; returns the norm before clipping (NaN: step skipped)

  io::Config cfg_;
  io::Algorithm algorithm_;
  torch::Device device_;
  uint64_t dropout_seed_;
  std::shared_ptr<models::ActorCriticImpl> model_;
  std::unique_ptr<torch::optim::Adam> optimizer_;
  at::Generator dropout_generator_;  // the model's dropout, never the global generator
  Replicas replicas_;
  LossScaler scaler_;
};

}  // namespace exac::rl
