#include "src/rl/window.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace exac::rl {

ObservationWindow::ObservationWindow(int num_envs, int length, int features)
    : n_(num_envs), t_(length), f_(features) {
  if (length < 1) throw std::invalid_argument("window length must be >= 1, got " + std::to_string(length));
  data_.assign(static_cast<size_t>(n_) * t_ * f_, 0.0f);
  mask_.assign(static_cast<size_t>(n_) * t_, 0.0f);
}

void ObservationWindow::reset(int env) {
  std::fill_n(data_.begin() + static_cast<size_t>(env) * t_ * f_, t_ * f_, 0.0f);
  std::fill_n(mask_.begin() + static_cast<size_t>(env) * t_, t_, 0.0f);
}

void ObservationWindow::reset_all() {
  std::fill(data_.begin(), data_.end(), 0.0f);
  std::fill(mask_.begin(), mask_.end(), 0.0f);
}

void ObservationWindow::push(int env, const float* obs) {
  float* w = data_.data() + static_cast<size_t>(env) * t_ * f_;
  float* m = mask_.data() + static_cast<size_t>(env) * t_;
  std::copy(w + f_, w + t_ * f_, w);
  std::copy(obs, obs + f_, w + (t_ - 1) * f_);
  std::copy(m + 1, m + t_, m);
  m[t_ - 1] = 1.0f;
}

void ObservationWindow::push_all(const float* obs) {
  for (int i = 0; i < n_; ++i) push(i, obs + static_cast<size_t>(i) * f_);
}

void ObservationWindow::peek(int env, const float* obs, float* window_out, float* mask_out) const {
  const float* w = data_.data() + static_cast<size_t>(env) * t_ * f_;
  const float* m = mask_.data() + static_cast<size_t>(env) * t_;
  std::copy(w + f_, w + t_ * f_, window_out);
  std::copy(obs, obs + f_, window_out + (t_ - 1) * f_);
  std::copy(m + 1, m + t_, mask_out);
  mask_out[t_ - 1] = 1.0f;
}

void ObservationWindow::set(std::vector<float> data, std::vector<float> mask) {
  if (data.size() != data_.size() || mask.size() != mask_.size())
    throw std::invalid_argument("observation window: saved state has the wrong size");
  data_ = std::move(data);
  mask_ = std::move(mask);
}

}  // namespace exac::rl
