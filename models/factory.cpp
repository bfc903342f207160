#include <torch/torch.h>

#include <stdexcept>

#include "models/actor_critic.hpp"
#include "models/baseline.hpp"
#include "models/recurrent.hpp"

namespace exac::models {

const char* gru_backend_name(GruBackend backend) {
  return backend == GruBackend::kFused ? "fused" : "reference";
}

GruBackend parse_gru_backend(const std::string& name) {
  if (name == "fused") return GruBackend::kFused;
  if (name == "reference") return GruBackend::kReference;
  throw std::invalid_argument("model.gru_backend must be fused or reference, got '" + name + "'");
}

void ActorCriticImpl::set_mode(const std::string& mode) {
  if (mode != this->mode())
    throw std::invalid_argument("model " + spec().kind + " has no mode '" + mode + "'");
}

PolicyOutput ActorCriticImpl::forward_mode(const torch::Tensor& window, const torch::Tensor& mask,
                                           const std::string& mode) {
  set_mode(mode);
  return forward(window, mask);
}

std::vector<std::string> model_kinds() {
  return {"baseline", "framestack", "model1", "model2", "model3", "model4"};
}

std::shared_ptr<ActorCriticImpl> make_model(const ModelSpec& spec) {
  if (spec.kind == "baseline" || spec.kind == "framestack") return std::make_shared<BaselineImpl>(spec);
  if (spec.kind == "model1" || spec.kind == "model2" || spec.kind == "model3" || spec.kind == "model4")
    return std::make_shared<RecurrentActorCriticImpl>(spec);
  std::string known;
  for (const auto& k : model_kinds()) known += (known.empty() ? "" : ", ") + k;
  throw std::invalid_argument("unknown model '" + spec.kind + "' (known: " + known + ")");
}

std::shared_ptr<ActorCriticImpl> copy_model(ActorCriticImpl& model) {
  ModelSpec spec = model.spec();
  auto copy = make_model(spec);
  if (!model.mode().empty()) copy->set_mode(model.mode());
  torch::NoGradGuard no_grad;
  const auto src = model.named_parameters();
  for (auto& p : copy->named_parameters()) p.value().copy_(src[p.key()]);
  const auto src_buffers = model.named_buffers();
  for (auto& b : copy->named_buffers()) b.value().copy_(src_buffers[b.key()]);
  copy->train(model.is_training());
  return copy;
}

}  // namespace exac::models
