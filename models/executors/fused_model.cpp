#include "models/executors/fused_model.hpp"

#include <ATen/autocast_mode.h>
#include <torch/torch.h>

#include <Eigen/Core>
#include <cmath>

#include "models/executors/fused_heads.hpp"
#include "models/executors/linear_map.hpp"

namespace exac::models {

bool FusedModel::training_applies(const torch::Tensor& window) const {
  return window.device().is_cpu() && window.scalar_type() == torch::kFloat && !at::autocast::is_cpu_enabled();
}

PolicyOutput FusedModel::train(const torch::Tensor& window, const torch::Tensor& mask, PathMode mode) {
  const int64_t newest_step = window.size(1) - 1;
  PolicyOutput out;
  std::vector<HeadTrainPart> parts;
  for (PathMode name : mode_paths(mode)) {
    Path& p = model_.path(name);
    torch::Tensor s = p.gru->forward(window, mask);  // the hand GRU (fused_gru.hpp)
    if (p.norm) s = p.norm->forward(s);
    parts.push_back({s, p.project ? &p.project : nullptr, path_weight(mode)});
    const torch::Tensor newest = s.select(1, newest_step);
    out.hidden[path_mode_name(name)] = p.project ? p.project->forward(newest) : newest;
  }
  const torch::Tensor newest = window.select(1, newest_step);
  auto actor = head_training(model_.actor(), parts, mask, newest);
  auto critic = head_training(model_.critic(), parts, mask, newest);
  return with_heads(std::move(out), actor, critic);
}

bool FusedModel::inference_applies(const torch::Tensor& window) const {
  return !torch::GradMode::is_enabled() && !model_.is_training() && training_applies(window);
}

torch::Tensor FusedModel::path_states(PathMode name, const torch::Tensor& window, const torch::Tensor& mask) {
  Path& p = model_.path(name);
  torch::Tensor h = p.gru->forward(window, mask).contiguous();  // the inference kernel (packed_gru.hpp)
  const int64_t rows = h.size(0) * h.size(1), width = h.size(2);
  if (p.norm) {
    // LayerNorm over the last dimension, in place (h is this call's own buffer).
    MutableMap x(h.data_ptr<float>(), rows, width);
    const Eigen::Map<const Eigen::ArrayXf> gamma(p.norm->weight.data_ptr<float>(), width);
    const Eigen::Map<const Eigen::ArrayXf> beta(p.norm->bias.data_ptr<float>(), width);
    const float eps = static_cast<float>(p.norm->options.eps());
    for (int64_t r = 0; r < rows; ++r) {
      auto row = x.row(r).array();
      row -= row.mean();
      row *= 1.0f / std::sqrt(row.square().mean() + eps);
      row = row * gamma.transpose() + beta.transpose();
    }
  }
  return h;
}

PolicyOutput FusedModel::infer(const torch::Tensor& window_in, const torch::Tensor& mask_in, PathMode mode,
                               Outputs outputs) {
  const torch::Tensor window = window_in.contiguous();
  const torch::Tensor mask = mask_in.to(torch::kFloat).contiguous();
  const int64_t b = window.size(0), t = window.size(1);
  const float weight = path_weight(mode);
  std::vector<torch::Tensor> states;
  std::vector<HeadPart> parts;
  PolicyOutput out;
  for (PathMode name : mode_paths(mode)) {
    states.push_back(path_states(name, window, mask));
    const torch::Tensor& s = states.back();
    const Path& p = model_.path(name);
    parts.push_back({s.data_ptr<float>(), s.size(2), p.project ? &p.project : nullptr, weight});
    if (outputs != Outputs::kAll) continue;
    // The newest step's state, projected (what PolicyOutput::hidden holds).
    const torch::Tensor newest = s.select(1, t - 1).contiguous();
    if (p.project) {
      torch::Tensor h = torch::empty({b, p.project->weight.size(0)});
      linear(ConstMap(newest.data_ptr<float>(), b, s.size(2)), p.project,
             MutableMap(h.data_ptr<float>(), b, h.size(1)));
      out.hidden[path_mode_name(name)] = h;
    } else {
      out.hidden[path_mode_name(name)] = newest;
    }
  }
  auto actor = head_inference(model_.actor(), parts, b, t, mask.data_ptr<float>(), window.data_ptr<float>());
  out.logits = actor.out;
  if (outputs == Outputs::kLogits) return out;
  auto critic =
      head_inference(model_.critic(), parts, b, t, mask.data_ptr<float>(), window.data_ptr<float>());
  return with_heads(std::move(out), actor, critic);
}

PolicyOutput FusedModel::carried_heads(const torch::Tensor& h, const torch::Tensor& critic_h,
                                       const torch::Tensor& newest) {
  const int64_t rows = h.size(0);
  PolicyOutput out;
  out.hidden = {{path_mode_name(PathMode::kUni), h}};
  if (inference_applies(h)) {
    const torch::Tensor states = h.contiguous(), obs = newest.to(torch::kFloat).contiguous();
    const std::vector<float> one(static_cast<size_t>(rows), 1.0f);
    const std::vector<HeadPart> parts{{states.data_ptr<float>(), states.size(1), nullptr, 1.0f}};
    auto actor = head_inference(model_.actor(), parts, rows, 1, one.data(), obs.data_ptr<float>());
    auto critic = head_inference(model_.critic(), parts, rows, 1, one.data(), obs.data_ptr<float>());
    return with_heads(std::move(out), actor, critic);
  }
  const torch::Tensor one = torch::ones({rows, 1});
  auto actor = head_training(model_.actor(), {{h.unsqueeze(1), nullptr, 1.0}}, one, newest);
  auto critic = head_training(model_.critic(), {{critic_h.unsqueeze(1), nullptr, 1.0}}, one, newest);
  return with_heads(std::move(out), actor, critic);
}

PolicyOutput FusedModel::carried_policy_value(const torch::Tensor& h_in, const torch::Tensor& newest) {
  const torch::Tensor h = h_in.contiguous(), obs = newest.to(torch::kFloat).contiguous();
  const int64_t rows = h.size(0);
  PolicyOutput out;
  out.logits = torch::empty({rows, model_.actor().out()->weight.size(0)});
  out.value = torch::empty({rows});
  head_step_inference(model_.actor(), h.data_ptr<float>(), rows, h.size(1), obs.data_ptr<float>(),
                      out.logits.data_ptr<float>());
  head_step_inference(model_.critic(), h.data_ptr<float>(), rows, h.size(1), obs.data_ptr<float>(),
                      out.value.data_ptr<float>());
  return out;
}

void FusedModel::carried_policy_value_host(const float* h, const float* newest, int64_t rows, float* logits,
                                           float* value) {
  const int64_t width = model_.actor().hidden()->weight.size(1) - model_.actor().features();  // the states'
  head_step_inference(model_.actor(), h, rows, width, newest, logits);
  head_step_inference(model_.critic(), h, rows, width, newest, value);
}

}  // namespace exac::models
