#pragma once
// Per-env windows of the last T observations: [N, T, F] oldest to newest,
// the newest at index T-1, zero-padded at the front after an episode start,
// with a validity mask [N, T] (1 for real steps). Plain C++.
#include <cstdint>
#include <vector>

namespace exac::rl {

class ObservationWindow {
 public:
  ObservationWindow(int num_envs = 0, int length = 1, int features = 4);

  int num_envs() const { return n_; }
  int length() const { return t_; }
  int features() const { return f_; }

  void reset(int env);  // episode start: all padding
  void reset_all();
  void push(int env, const float* obs);  // obs: [F]; the oldest step falls out
  void push_all(const float* obs);       // obs: [N, F]
  // What env's window would be after push(env, obs), without changing it.
  void peek(int env, const float* obs, float* window_out, float* mask_out) const;

  const float* data() const { return data_.data(); }  // [N, T, F]
  const float* mask() const { return mask_.data(); }  // [N, T]
  const std::vector<float>& data_vector() const { return data_; }
  const std::vector<float>& mask_vector() const { return mask_; }
  void set(std::vector<float> data, std::vector<float> mask);  // checkpoints

 private:
  int n_, t_, f_;
  std::vector<float> data_, mask_;
};

}  // namespace exac::rl
