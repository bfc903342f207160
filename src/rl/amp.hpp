#pragma once
// Internal: mixed precision. Autocast runs bf16 on CPU and fp16 on CUDA; fp16
// needs a dynamic loss scale (as torch.cuda.amp.GradScaler). Includes LibTorch.
#include <torch/types.h>

#include <cstdint>
#include <vector>

namespace exac::rl {

// Autocast for the lifetime of the scope, when enabled.
class AutocastScope {
 public:
  AutocastScope(bool enabled, const torch::Device& device);
  ~AutocastScope();
  AutocastScope(const AutocastScope&) = delete;
  AutocastScope& operator=(const AutocastScope&) = delete;

 private:
  bool enabled_, cuda_;
};

// The loss is multiplied by scale() before backward; unscale() divides the
// gradients back. A step with an inf or NaN gradient is skipped and the scale
// halves (never below 1); every `interval` good steps it doubles.
class LossScaler {
 public:
  static constexpr double kInitialScale = 65536.0;
  static constexpr int64_t kGrowthInterval = 2000;

  explicit LossScaler(bool enabled = false) : enabled_(enabled) {}
  bool enabled() const { return enabled_; }
  double scale() const { return scale_; }
  int64_t good_steps() const { return good_steps_; }
  void set_state(double scale, int64_t good_steps) {
    scale_ = scale;
    good_steps_ = good_steps;
  }

  torch::Tensor scale_loss(const torch::Tensor& loss) const { return enabled_ ? loss * scale_ : loss; }
  // Divides every defined gradient by the scale. Returns false when one is
  // not finite (the caller skips the step); updates the scale either way.
  bool unscale(const std::vector<torch::Tensor>& parameters);

 private:
  bool enabled_;
  double scale_ = kInitialScale;
  int64_t good_steps_ = 0;  // steps since the scale last fell
};

}  // namespace exac::rl
