#include "src/rl/returns.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>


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

namespace {

// What both fits report of the pairs (R_k, V_k), population moments; n > 0.
struct PairMoments {
  double mean_value = 0, mean_return = 0, std_value = 0, std_return = 0;
  double correlation = 0;                                  // 0 where either side is constant
  double squared_error = 0, squared_deviation = 0;         // sum (R - V)^2, sum (R - mean R)^2
  double mean_abs_error = 0, constant_mean_abs_error = 0;  // mean |R - V|, mean |R - mean R|
  // Returns equal to float rounding (a solved task's bootstrapped returns)
  // leave nothing to explain: a ratio over Var[R] would divide by noise.
  bool constant_returns = false;
};

PairMoments pair_moments(const std::vector<float>& returns, const std::vector<float>& values) {
  const auto n = static_cast<double>(returns.size());
  PairMoments m;
  double sv = 0, sr = 0;
  for (size_t k = 0; k < returns.size(); ++k) {
    sv += values[k];
    sr += returns[k];
  }
  m.mean_value = sv / n;
  m.mean_return = sr / n;
  double vv = 0, vr = 0, abs_err = 0, abs_dev = 0;
  for (size_t k = 0; k < returns.size(); ++k) {
    const double dv = values[k] - m.mean_value, dr = returns[k] - m.mean_return;
    const double e = static_cast<double>(returns[k]) - values[k];
    vv += dv * dv;
    m.squared_deviation += dr * dr;
    vr += dv * dr;
    m.squared_error += e * e;
    abs_err += std::abs(e);
    abs_dev += std::abs(dr);
  }
  const double rr = m.squared_deviation;
  m.std_value = std::sqrt(vv / n);
  m.std_return = std::sqrt(rr / n);
  m.correlation = vv > 0 && rr > 0 ? vr / std::sqrt(vv * rr) : 0.0;
  m.mean_abs_error = abs_err / n;
  m.constant_mean_abs_error = abs_dev / n;
  m.constant_returns = m.std_return <= 1e-4 * std::max(1.0, std::abs(m.mean_return));
  return m;
}

}  // namespace

ValueFit value_fit(const std::vector<ValueTrace>& traces, double gamma, double value_scale) {
  std::vector<float> returns, values;
  for (const auto& tr : traces) {
    const double boot = tr.truncated ? value_scale * tr.bootstrap : 0.0;
    const auto r = discounted_returns(tr.rewards, gamma, boot);
    returns.insert(returns.end(), r.begin(), r.end());
    for (float v : tr.values) values.push_back(static_cast<float>(value_scale * v));
  }
  if (returns.size() != values.size())
    throw std::invalid_argument("value_fit: a trace has " + std::to_string(values.size()) + " values for " +
                                std::to_string(returns.size()) + " rewards");
  ValueFit f;
  f.steps = static_cast<int64_t>(returns.size());
  if (f.steps == 0) return f;
  const PairMoments m = pair_moments(returns, values);
  f.mean_value = m.mean_value;
  f.mean_return = m.mean_return;
  f.std_value = m.std_value;
  f.std_return = m.std_return;
  f.mean_abs_error = m.mean_abs_error;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  f.explained_variance =
      m.constant_returns ? nan : explained_variance(returns.data(), values.data(), f.steps);
  f.correlation = m.constant_returns ? nan : m.correlation;
  return f;
}

MonteCarloFit monte_carlo_fit(const std::vector<ValueTrace>& traces, double gamma, double value_scale,
                              double tolerance) {
  if (!(gamma > 0.0 && gamma <= 1.0))
    throw std::invalid_argument("monte_carlo_fit: gamma must be in (0, 1], got " + std::to_string(gamma));
  if (!(tolerance > 0.0 && tolerance < 1.0))
    throw std::invalid_argument("monte_carlo_fit: tolerance must be in (0, 1), got " +
                                std::to_string(tolerance));
  MonteCarloFit f;
  f.tolerance = tolerance;
  // Undiscounted (gamma 1), a truncated episode's tail never fades: only terminated episodes count.
  f.horizon = gamma < 1.0 ? static_cast<int64_t>(std::ceil(std::log(tolerance) / std::log(gamma) - 1e-9))
                          : std::numeric_limits<int64_t>::max();
  std::vector<float> returns, values;
  for (const auto& tr : traces) {
    if (tr.values.size() != tr.rewards.size())
      throw std::invalid_argument("monte_carlo_fit: a trace has " + std::to_string(tr.values.size()) +
                                  " values for " + std::to_string(tr.rewards.size()) + " rewards");
    const int64_t length = static_cast<int64_t>(tr.rewards.size());
    // Steps t with T - t >= horizon of a truncated episode; every step of a terminated one.
    const int64_t counted = !tr.truncated ? length : length >= f.horizon ? length - f.horizon + 1 : 0;
    if (counted == 0) continue;
    const auto r = discounted_returns(tr.rewards, gamma, 0.0);
    returns.insert(returns.end(), r.begin(), r.begin() + counted);
    for (int64_t t = 0; t < counted; ++t) values.push_back(static_cast<float>(value_scale * tr.values[t]));
    ++f.episodes;
    if (!tr.truncated) ++f.terminated_episodes;
  }
  f.steps = static_cast<int64_t>(returns.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (f.steps == 0) {
    f.mean_value = f.mean_return = f.std_return = f.r_squared = f.explained_variance = f.correlation = nan;
    f.rmse = f.constant_rmse = f.mean_abs_error = f.constant_mean_abs_error = nan;
    return f;
  }
  const PairMoments m = pair_moments(returns, values);
  f.mean_value = m.mean_value;
  f.mean_return = m.mean_return;
  f.std_return = m.std_return;
  f.rmse = std::sqrt(m.squared_error / static_cast<double>(f.steps));
  f.constant_rmse = m.std_return;
  f.mean_abs_error = m.mean_abs_error;
  f.constant_mean_abs_error = m.constant_mean_abs_error;
  f.r_squared = m.constant_returns ? nan : 1.0 - m.squared_error / m.squared_deviation;
  f.explained_variance =
      m.constant_returns ? nan : explained_variance(returns.data(), values.data(), f.steps);
  f.correlation = m.constant_returns ? nan : m.correlation;
  return f;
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

double explained_variance(const float* returns, const float* values, int64_t n) {
  double mean_r = 0, var_r = 0, mean_e = 0, var_e = 0;
  for (int64_t k = 0; k < n; ++k) {
    mean_r += returns[k];
    mean_e += returns[k] - values[k];
  }
  mean_r /= n;
  mean_e /= n;
  for (int64_t k = 0; k < n; ++k) {
    var_r += (returns[k] - mean_r) * (returns[k] - mean_r);
    const double e = returns[k] - values[k] - mean_e;
    var_e += e * e;
  }
  return var_r > 0 ? 1.0 - var_e / var_r : 0.0;
}

}  // namespace exac::rl
