#include <torch/torch.h>

#include <stdexcept>

#include "models/actor_critic.hpp"
#include "models/baseline.hpp"
#include "models/recurrent.hpp"

namespace exac::models {

void ActorCriticImpl::set_mode(PathMode mode) {
  if (mode != this->mode())
    throw std::invalid_argument(std::string("model ") + model_kind_name(spec().kind) + " has no mode '" +
                                path_mode_name(mode) + "'");
}

void ActorCriticImpl::register_action_parameters(const ModelSpec& spec) {
  if (!spec.continuous) return;
  log_std_ = register_parameter("log_std", torch::full({spec.num_actions}, spec.log_std_init));
}

PolicyOutput ActorCriticImpl::forward_mode(const torch::Tensor& window, const torch::Tensor& mask,
                                           PathMode mode) {
  set_mode(mode);
  return forward(window, mask);
}

CarriedStep ActorCriticImpl::forward_step(const torch::Tensor& /*obs*/, const torch::Tensor& /*state*/) {
  throw std::logic_error(std::string("model ") + model_kind_name(spec().kind) + " carries no state");
}

PolicyOutput ActorCriticImpl::forward_sequence_mode(const torch::Tensor& /*obs*/,
                                                    const torch::Tensor& /*starts*/,
                                                    const torch::Tensor& /*state*/, int64_t /*bptt*/,
                                                    PathMode /*mode*/) {
  throw std::logic_error(std::string("model ") + model_kind_name(spec().kind) + " carries no state");
}

PolicyOutput ActorCriticImpl::forward_sequence_last(const torch::Tensor& obs, const torch::Tensor& starts,
                                                    const torch::Tensor& state) {
  const int64_t l = obs.size(0), b = obs.size(1);
  const PolicyOutput all = forward_sequence(obs, starts, state, l);
  PolicyOutput out;
  out.logits = all.logits.slice(0, (l - 1) * b, l * b);
  out.value = all.value.slice(0, (l - 1) * b, l * b);
  for (const auto& [path, h] : all.hidden) out.hidden[path] = h.slice(0, (l - 1) * b, l * b);
  return out;
}

std::shared_ptr<ActorCriticImpl> make_model(const ModelSpec& spec) {
  if (spec.memory == Memory::kCarried && !has_carried_memory(spec.kind))
    throw std::invalid_argument(std::string("model.memory = carried: ") + model_kind_name(spec.kind) +
                                " has no carried mode; model1, model2 and model4 have one");
  if (is_mlp(spec.kind)) return std::make_shared<BaselineImpl>(spec);
  return std::make_shared<RecurrentActorCriticImpl>(spec);
}

std::shared_ptr<ActorCriticImpl> copy_model(ActorCriticImpl& model) {
  ModelSpec spec = model.spec();
  auto copy = make_model(spec);
  if (model.mode() != PathMode::kNone) copy->set_mode(model.mode());
  torch::NoGradGuard no_grad;
  const auto src = model.named_parameters();
  for (auto& p : copy->named_parameters()) p.value().copy_(src[p.key()]);
  const auto src_buffers = model.named_buffers();
  for (auto& b : copy->named_buffers()) b.value().copy_(src_buffers[b.key()]);
  copy->train(model.is_training());
  return copy;
}

}  // namespace exac::models
