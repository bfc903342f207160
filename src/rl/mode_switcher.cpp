#include "src/rl/mode_switcher.hpp"

#include <exception>
#include <thread>

namespace exac::rl {

SwitchRecord ModeSwitcher::compare(int64_t episode, const std::string& current, const std::string& other,
                                   const Evaluator& evaluate) const {
  SwitchRecord r{episode, current, other, 0.0, 0.0, false};
  std::exception_ptr errors[2];
  auto run = [&](int k, const std::string& mode, double* out) {
    try {
      *out = evaluate(mode, first_seed_, episodes_);
    } catch (...) {
      errors[k] = std::current_exception();
    }
  };
  std::thread a(run, 0, current, &r.current_mean);
  std::thread b(run, 1, other, &r.other_mean);
  a.join();
  b.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  r.switched = should_switch(r.current_mean, r.other_mean, threshold_);
  return r;
}

}  // namespace exac::rl
