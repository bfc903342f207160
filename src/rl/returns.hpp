#pragma once
// Returns and advantages as free functions on plain arrays, time-major
// [T, N] (index t * N + i), so that they can be checked against worked
// examples without LibTorch.
#include <cstdint>
#include <vector>

namespace exac::rl {

// eq. 21: R_t = r_t + gamma R_{t+1}, with R_T = bootstrap (V(s_T) when the
// episode was truncated, 0 when it terminated).
std::vector<float> discounted_returns(const std::vector<float>& rewards, double gamma,
                                      double bootstrap = 0.0);

// GAE(lambda) (Schulman et al. 2016):
//   delta_t = r_t + gamma * (1 - terminated_t) * next_value_t - value_t
//   A_t     = delta_t + gamma * lambda * (1 - ended_t) * A_{t+1}
// next_value_t is V(s_{t+1}); where an episode ended at t it is V of the
// final observation (bootstraps a truncation; ignored on termination).
// ended_t = terminated_t or truncated_t cuts the recursion. returns = A + V.
// With lambda = 1 and a whole episode this is eq. 22: R_t - V(s_t).
void gae(int64_t steps, int64_t envs, double gamma, double lambda, const float* rewards, const float* values,
         const float* next_values, const uint8_t* terminated, const uint8_t* ended, float* advantages,
         float* returns);

// 1 - Var[R - V] / Var[R] over n rows (population variances); 0 when Var[R] = 0.
double explained_variance(const float* returns, const float* values, int64_t n);

// What a critic predicted along one played episode, beside what followed.
struct ValueTrace {
  std::vector<float> values;   // V of the window at each step
  std::vector<float> rewards;  // the reward that step earned
  bool truncated = false;      // ended by the time limit, not in a terminal state
  float bootstrap = 0.0f;      // V of the final window when truncated
};

// How well the values track the discounted returns that followed them:
// R_t = r_t + gamma R_{t+1}, from R_T = bootstrap of a truncated episode (as
// training bootstraps it) or 0. Values are multiplied by value_scale first
// (the critic of a run with train.normalize_rewards predicts returns of
// scaled rewards). Over every step of every episode.
struct ValueFit {
  int64_t steps = 0;
  double mean_value = 0.0, mean_return = 0.0;
  double std_value = 0.0, std_return = 0.0;  // population
  // 1 - Var[R - V] / Var[R] and Pearson's r; NaN when the returns are
  // constant to float rounding (std <= 1e-4 max(1, |mean|)); r is 0 for constant values.
  double explained_variance = 0.0;
  double correlation = 0.0;
  double mean_abs_error = 0.0;               // mean |R - V|
};
ValueFit value_fit(const std::vector<ValueTrace>& traces, double gamma, double value_scale = 1.0);

// z-score in place: (x - mean) / (std + eps), population std. A single
// element or a constant vector becomes zeros.
void zscore(float* x, int64_t n, double eps = 1e-8);

}  // namespace exac::rl
