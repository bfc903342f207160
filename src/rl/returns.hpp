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

// The critic against Monte-Carlo returns alone, so that it is not graded
// against its own bootstrap (docs/studies/README.md, item 7). R_t is the
// discounted sum of the rewards that followed, with nothing bootstrapped,
// over the steps whose true return gives the cut-off tail a weight of at
// most `tolerance`: every step of an episode that terminated, and the steps
// of a truncated one at least ceil(log(tolerance) / log(gamma)) steps before
// its end (gamma^(T - t) <= tolerance; R_t then misses at most tolerance
// times the return that the time limit cut off; with gamma 1 only
// terminated episodes count). Values are scaled by
// value_scale as in value_fit. The reference is the constant predictor:
// the mean of those returns, the best constant in hindsight, whose squared
// error is their variance, so r_squared = 1 - sum (R - V)^2 / sum (R -
// mean R)^2 is above 0 only where the critic beats it (bias included,
// unlike the explained variance).
inline constexpr double kMonteCarloTolerance = 0.01;
struct MonteCarloFit {
  double tolerance = kMonteCarloTolerance;
  int64_t horizon = 0;  // steps before a truncated episode's end that a step needs to count
  int64_t steps = 0;
  int64_t episodes = 0;                                          // episodes with at least one step counted
  int64_t terminated_episodes = 0;                               // of those, the ones that terminated
  double mean_value = 0.0, mean_return = 0.0, std_return = 0.0;  // population
  // NaN where no step counts, or (r_squared, explained variance,
  // correlation) where the returns are constant to float rounding.
  double r_squared = 0.0, explained_variance = 0.0, correlation = 0.0;
  double rmse = 0.0, constant_rmse = 0.0;                      // sqrt mean (R - V)^2; std_return
  double mean_abs_error = 0.0, constant_mean_abs_error = 0.0;  // mean |R - V|; mean |R - mean R|
};
// Throws std::invalid_argument for gamma outside (0, 1], tolerance outside (0, 1), or a
// trace whose values and rewards do not pair up.
MonteCarloFit monte_carlo_fit(const std::vector<ValueTrace>& traces, double gamma, double value_scale = 1.0,
                              double tolerance = kMonteCarloTolerance);

// z-score in place: (x - mean) / (std + eps), population std. A single
// element or a constant vector becomes zeros.
void zscore(float* x, int64_t n, double eps = 1e-8);

}  // namespace exac::rl
