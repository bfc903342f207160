#pragma once
// Dynamic mode switching (the paper's Model-4): every K episodes both modes
// are evaluated greedily on the same seeds, at once on two threads, and the
// model switches when the other mode earns at least `threshold` more.
#include <cstdint>
#include <functional>
#include <string>

#include "models/model_spec.hpp"

namespace exac::rl {

struct SwitchRecord {
  int64_t episode = 0;
  models::PathMode current = models::PathMode::kNone, other = models::PathMode::kNone;
  double current_mean = 0.0, other_mean = 0.0;
  bool switched = false;
};

class ModeSwitcher {
 public:
  // Mean greedy reward of `mode` over episodes seeded first_seed .. first_seed + count - 1.
  using Evaluator = std::function<double(models::PathMode mode, uint64_t first_seed, int64_t count)>;

  ModeSwitcher(double threshold, int64_t episodes, uint64_t first_seed)
      : threshold_(threshold), episodes_(episodes), first_seed_(first_seed) {}

  // other >= (1 + threshold) * current
  // "At least threshold more" relative to |current|, so that it also holds
  // for negative rewards (Acrobot, MountainCar: -1 per step), where
  // (1 + threshold) * current would lie below current.
  static bool should_switch(double current_mean, double other_mean, double threshold) {
    if (current_mean < 0) return other_mean >= current_mean - threshold * current_mean;
    return other_mean >= (1.0 + threshold) * current_mean;
  }

  // Runs evaluate(current) and evaluate(other) concurrently on two threads,
  // on identical seeds. The evaluator must be safe to call from two threads
  // (exac's gives each its own copy of the model).
  SwitchRecord compare(int64_t episode, models::PathMode current, models::PathMode other,
                       const Evaluator& evaluate) const;

 private:
  double threshold_;
  int64_t episodes_;
  uint64_t first_seed_;
};

}  // namespace exac::rl
