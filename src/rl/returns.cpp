#include "src/rl/returns.hpp"

#include <cmath>

namespace exac::rl {

std::vector<float> discounted_returns(const std::vector<float>& rewards, double gamma, double bootstrap) {
  std::vector<float> out(rewards.size());
  double running = bootstrap;
  for (size_t k = rewards.size(); k-- > 0;) {
    running = rewards[k] + gamma * running;
    out[k] = static_cast<float>(running);
  }
  return out;
}

void gae(int64_t steps, int64_t envs, double gamma, double lambda, const float* rewards, const float* values,
         const float* next_values, const uint8_t* terminated, const uint8_t* ended, float* advantages,
         float* returns) {
  for (int64_t i = 0; i < envs; ++i) {
    double running = 0.0;
    for (int64_t t = steps; t-- > 0;) {
      const int64_t k = t * envs + i;
      const double not_term = terminated[k] ? 0.0 : 1.0;
      const double not_end = ended[k] ? 0.0 : 1.0;
      const double delta = rewards[k] + gamma * not_term * next_values[k] - values[k];
      running = delta + gamma * lambda * not_end * running;
      advantages[k] = static_cast<float>(running);
      returns[k] = static_cast<float>(running + values[k]);
    }
  }
}

void zscore(float* x, int64_t n, double eps) {
  if (n <= 0) return;
  double mean = 0.0;
  for (int64_t k = 0; k < n; ++k) mean += x[k];
  mean /= static_cast<double>(n);
  double var = 0.0;
  for (int64_t k = 0; k < n; ++k) var += (x[k] - mean) * (x[k] - mean);
  const double sd = std::sqrt(var / static_cast<double>(n));
  for (int64_t k = 0; k < n; ++k) x[k] = static_cast<float>((x[k] - mean) / (sd + eps));
}

}  // namespace exac::rl
