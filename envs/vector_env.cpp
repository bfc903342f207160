#include "envs/vector_env.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace exac::envs {

VectorEnv::VectorEnv(const EnvSettings& settings, int num_envs, uint64_t seed) : seed_(seed) {
  if (num_envs <= 0) throw std::invalid_argument("num_envs must be > 0, got " + std::to_string(num_envs));
  envs_.reserve(num_envs);
  for (int i = 0; i < num_envs; ++i) envs_.push_back(make_env(settings, seed + i));
  obs_size_ = envs_.front()->observation_size();
  obs_.assign(static_cast<size_t>(num_envs) * obs_size_, 0.0f);
  final_obs_ = obs_;
  rewards_.assign(num_envs, 0.0f);
  terminated_.assign(num_envs, 0);
  truncated_.assign(num_envs, 0);
  final_regime_.assign(num_envs, 0);
}

void VectorEnv::reset() {
  for (int i = 0; i < num_envs(); ++i) {
    envs_[i]->reset(seed_ + static_cast<uint64_t>(i), obs_.data() + i * obs_size_);
    terminated_[i] = truncated_[i] = 0;
    rewards_[i] = 0.0f;
  }
}

void VectorEnv::step(const int* actions) {
  for (int i = 0; i < num_envs(); ++i)
    finish_step(i, envs_[i]->step(actions[i], obs_.data() + i * obs_size_));
}

void VectorEnv::step(const double* actions) {
  const int a = num_actions();
  for (int i = 0; i < num_envs(); ++i)
    finish_step(i, envs_[i]->step(actions + static_cast<size_t>(i) * a, obs_.data() + i * obs_size_));
}

void VectorEnv::finish_step(int i, const StepResult& r) {
  float* obs = obs_.data() + i * obs_size_;
  rewards_[i] = static_cast<float>(r.reward);
  terminated_[i] = r.terminated;
  truncated_[i] = r.truncated;
  if (r.terminated || r.truncated) {
    std::copy(obs, obs + obs_size_, final_obs_.data() + i * obs_size_);
    final_regime_[i] = envs_[i]->regime();
    envs_[i]->reset(obs);
  }
}

std::vector<EnvState> VectorEnv::states() const {
  std::vector<EnvState> out;
  out.reserve(envs_.size());
  for (const auto& e : envs_) out.push_back(e->state());
  return out;
}

void VectorEnv::set_states(const std::vector<EnvState>& states,
                           const std::vector<float>& observations) {
  if (states.size() != envs_.size() || observations.size() != obs_.size())
    throw std::invalid_argument("VectorEnv: saved state is for " + std::to_string(states.size()) +
                                " envs, this VectorEnv has " + std::to_string(envs_.size()));
  for (size_t i = 0; i < envs_.size(); ++i) envs_[i]->set_state(states[i]);
  obs_ = observations;
}

RunningNormalizer::RunningNormalizer(int size, double clip, double epsilon)
    : mean_(size, 0.0), var_(size, 1.0), count_(1e-4), clip_(clip), epsilon_(epsilon) {}

void RunningNormalizer::update(const float* batch, int rows) {
  if (frozen_ || rows <= 0) return;
  const int f = size();
  for (int j = 0; j < f; ++j) {
    double m = 0.0;
    for (int r = 0; r < rows; ++r) m += batch[r * f + j];
    m /= rows;
    double v = 0.0;
    for (int r = 0; r < rows; ++r) {
      const double d = batch[r * f + j] - m;
      v += d * d;
    }
    v /= rows;
    const double delta = m - mean_[j];
    const double total = count_ + rows;
    mean_[j] += delta * rows / total;
    const double m2 = var_[j] * count_ + v * rows + delta * delta * count_ * rows / total;
    var_[j] = m2 / total;
  }
  count_ += rows;
}

void RunningNormalizer::normalize(const float* in, float* out, int rows) const {
  const int f = size();
  for (int j = 0; j < f; ++j) {
    const double mean = mean_[j];
    const double inv = 1.0 / std::sqrt(var_[j] + epsilon_);
    for (int r = 0; r < rows; ++r) {
      const double z = (in[r * f + j] - mean) * inv;
      out[r * f + j] = static_cast<float>(std::clamp(z, -clip_, clip_));
    }
  }
}

void RunningNormalizer::set_statistics(std::vector<double> mean, std::vector<double> var, double count) {
  if (mean.size() != var.size()) throw std::invalid_argument("normalizer: mean and var sizes differ");
  mean_ = std::move(mean);
  var_ = std::move(var);
  count_ = count;
}

}  // namespace exac::envs
