#include "src/rl/amp.hpp"

#include <ATen/autocast_mode.h>
#include <torch/torch.h>

#include <algorithm>

namespace exac::rl {

// bf16 on CPU: linear layers run in bf16, the GRU stays fp32 (docs/platform.md).
AutocastScope::AutocastScope(bool enabled, const torch::Device& device)
    : enabled_(enabled), cuda_(device.is_cuda()) {
  if (!enabled_) return;
  if (cuda_) {
    at::autocast::set_enabled(true);
  } else {
    at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
    at::autocast::set_cpu_enabled(true);
  }
}

AutocastScope::~AutocastScope() {
  if (!enabled_) return;
  if (cuda_)
    at::autocast::set_enabled(false);
  else
    at::autocast::set_cpu_enabled(false);
  at::autocast::clear_cache();
}

bool LossScaler::unscale(const std::vector<torch::Tensor>& parameters) {
  bool finite = true;
  for (const auto& p : parameters) {
    if (!p.grad().defined()) continue;
    p.mutable_grad().div_(scale_);
    finite = finite && torch::isfinite(p.grad()).all().item<bool>();
  }
  if (!finite) {
    scale_ = std::max(1.0, scale_ / 2);
    good_steps_ = 0;
    return false;
  }
  if (++good_steps_ % kGrowthInterval == 0) scale_ *= 2;
  return true;
}

}  // namespace exac::rl
