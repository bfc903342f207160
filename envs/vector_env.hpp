#pragma once
// N environments stepped together with autoreset. Env i is seeded seed + i at
// the first reset. When an episode ends, the observation returned for that env
// is the first of its next episode (as Stable-Baselines3's VecEnv and
// Gymnasium's SAME_STEP autoreset mode); the last observation of the ended
// episode is kept in final_observation(i).
#include <cstdint>
#include <memory>
#include <vector>

#include "envs/env.hpp"
#include "envs/registry.hpp"

namespace exac::envs {

class VectorEnv {
 public:
  VectorEnv(const EnvSettings& settings, int num_envs, uint64_t seed);

  int num_envs() const { return static_cast<int>(envs_.size()); }
  int observation_size() const { return obs_size_; }
  int num_actions() const { return envs_.front()->num_actions(); }

  void reset();                   // env i: reset(seed + i)
  void step(const int* actions);  // actions: [N]
  void step(const double* actions);  // continuous actions: [N, num_actions()]

  const float* observations() const { return obs_.data(); }  // [N, F]
  const float* final_observation(int i) const { return final_obs_.data() + i * obs_size_; }
  const float* rewards() const { return rewards_.data(); }  // [N]
  // The regime (Env::regime) of env i's last episode, valid when ended(i).
  int64_t final_regime(int i) const { return final_regime_[i]; }
  bool terminated(int i) const { return terminated_[i] != 0; }
  bool truncated(int i) const { return truncated_[i] != 0; }
  bool ended(int i) const { return terminated_[i] != 0 || truncated_[i] != 0; }

  Env& env(int i) { return *envs_[i]; }
  const Env& env(int i) const { return *envs_[i]; }
  std::vector<EnvState> states() const;
  // Restores env states and the current observations.
  void set_states(const std::vector<EnvState>& states, const std::vector<float>& observations);

 private:
  // Env i's step result into the buffers, and its reset when the episode ended.
  void finish_step(int i, const StepResult& r);

  std::vector<std::unique_ptr<Env>> envs_;
  int obs_size_;
  uint64_t seed_;
  std::vector<float> obs_, final_obs_, rewards_;
  std::vector<uint8_t> terminated_, truncated_;
  std::vector<int64_t> final_regime_;
};

// Running mean and variance of observations (Chan et al.'s parallel update,
// as Stable-Baselines3's RunningMeanStd), applied between env and agent:
// z = clip((x - mean) / sqrt(var + eps), -clip, clip). Frozen: no updates.
class RunningNormalizer {
 public:
  explicit RunningNormalizer(int size = 0, double clip = 10.0, double epsilon = 1e-8);

  int size() const { return static_cast<int>(mean_.size()); }
  void update(const float* batch, int rows);  // batch: [rows, size]
  void normalize(const float* in, float* out, int rows) const;
  void set_frozen(bool frozen) { frozen_ = frozen; }
  bool frozen() const { return frozen_; }

  const std::vector<double>& mean() const { return mean_; }
  const std::vector<double>& var() const { return var_; }
  double count() const { return count_; }
  double clip() const { return clip_; }
  double epsilon() const { return epsilon_; }
  void set_statistics(std::vector<double> mean, std::vector<double> var, double count);

 private:
  std::vector<double> mean_, var_;
  double count_;
  double clip_, epsilon_;
  bool frozen_ = false;
};

}  // namespace exac::envs
