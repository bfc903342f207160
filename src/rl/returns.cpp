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
  double sv = 0, sr = 0, abs_err = 0;
  for (int64_t k = 0; k < f.steps; ++k) {
    sv += values[k];
    sr += returns[k];
    abs_err += std::abs(static_cast<double>(returns[k]) - values[k]);
  }
  f.mean_value = sv / f.steps;
  f.mean_return = sr / f.steps;
  f.mean_abs_error = abs_err / f.steps;
  double vv = 0, rr = 0, vr = 0;
  for (int64_t k = 0; k < f.steps; ++k) {
    const double dv = values[k] - f.mean_value, dr = returns[k] - f.mean_return;
    vv += dv * dv;
    rr += dr * dr;
    vr += dv * dr;
  }
  f.std_value = std::sqrt(vv / f.steps);
  f.std_return = std::sqrt(rr / f.steps);
  f.correlation = vv > 0 && rr > 0 ? vr / std::sqrt(vv * rr) : 0.0;
  // Returns equal to float rounding (a solved task's bootstrapped returns)
  // leave nothing to explain: 1 - Var[R - V] / Var[R] would divide by noise.
  const bool constant = f.std_return <= 1e-4 * std::max(1.0, std::abs(f.mean_return));
  f.explained_variance = constant ? std::numeric_limits<double>::quiet_NaN()
                                  : explained_variance(returns.data(), values.data(), f.steps);
  if (constant) f.correlation = std::numeric_limits<double>::quiet_NaN();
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
  std::vector<double> returns, values;
  for (const auto& tr : traces) {
    if (tr.values.size() != tr.rewards.size())
      throw std::invalid_argument("monte_carlo_fit: a trace has " + std::to_string(tr.values.size()) +
                                  " values for " + std::to_string(tr.rewards.size()) + " rewards");
    const int64_t length = static_cast<int64_t>(tr.rewards.size());
    // Steps t with T - t >= horizon of a truncated episode; every step of a terminated one.
    const int64_t counted = !tr.truncated ? length : length >= f.horizon ? length - f.horizon + 1 : 0;
    if (counted == 0) continue;
    const auto r = discounted_returns(tr.rewards, gamma, 0.0);
    for (int64_t t = 0; t < counted; ++t) {
      returns.push_back(r[t]);
      values.push_back(value_scale * tr.values[t]);
    }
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
  const double n = static_cast<double>(f.steps);
  double sv = 0, sr = 0;
  for (int64_t k = 0; k < f.steps; ++k) {
    sv += values[k];
    sr += returns[k];
  }
  f.mean_value = sv / n;
  f.mean_return = sr / n;
  double vv = 0, rr = 0, vr = 0, se = 0, abs_err = 0, abs_dev = 0, se_mean = 0;
  const double mean_error = f.mean_return - f.mean_value;
  for (int64_t k = 0; k < f.steps; ++k) {
    const double dv = values[k] - f.mean_value, dr = returns[k] - f.mean_return, e = returns[k] - values[k];
    vv += dv * dv;
    rr += dr * dr;
    vr += dv * dr;
    se += e * e;
    se_mean += (e - mean_error) * (e - mean_error);
    abs_err += std::abs(e);
    abs_dev += std::abs(dr);
  }
  f.std_return = std::sqrt(rr / n);
  f.rmse = std::sqrt(se / n);
  f.constant_rmse = f.std_return;
  f.mean_abs_error = abs_err / n;
  f.constant_mean_abs_error = abs_dev / n;
  const bool constant = f.std_return <= 1e-4 * std::max(1.0, std::abs(f.mean_return));
  f.r_squared = constant ? nan : 1.0 - se / rr;
  f.explained_variance = constant ? nan : 1.0 - se_mean / rr;
  f.correlation = constant ? nan : (vv > 0 ? vr / std::sqrt(vv * rr) : 0.0);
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
