#include "src/rl/mode_switcher.hpp"

#include "src/common/parallel.hpp"

namespace exac::rl {

SwitchRecord ModeSwitcher::compare(int64_t episode, models::PathMode current, models::PathMode other,
                                   const Evaluator& evaluate) const {
  SwitchRecord r{episode, current, other, 0.0, 0.0, false};
  // Both modes on threads of their own (not the caller's), with the same
  // per-thread LibTorch settings.
  run_parallel(
      2,
      [&](int64_t k) {
        (k == 0 ? r.current_mean : r.other_mean) = evaluate(k == 0 ? current : other, first_seed_, episodes_);
      },
      CallerThread::kWaits);
  r.switched = should_switch(r.current_mean, r.other_mean, threshold_);
  return r;
}

}  // namespace exac::rl
