#include "src/explain/report_parts.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "src/io/files.hpp"

namespace exac::explain {

std::string pct(double share) { return fmt::format("{:.0f}%", 100.0 * share); }

std::string html_attribute(const std::string& s) {
  std::string o;
  for (char c : html_escape(s)) o += c == '\'' ? std::string("&#39;") : std::string(1, c);
  return o;
}

std::string agreement_phrase(const std::vector<std::string>& variables, const std::vector<double>& rho) {
  int64_t lo = -1, hi = -1;
  double sum = 0.0;
  int n = 0;
  for (size_t j = 0; j < rho.size(); ++j) {
    if (!std::isfinite(rho[j])) continue;
    if (lo < 0 || rho[j] < rho[lo]) lo = static_cast<int64_t>(j);
    if (hi < 0 || rho[j] > rho[hi]) hi = static_cast<int64_t>(j);
    sum += rho[j], ++n;
  }
  if (n == 0) return "";
  const std::string verdict = rho[lo] >= 0.7   ? "rank the steps alike for every variable"
                              : rho[hi] < 0.3 ? "rank the steps differently for every variable"
                                              : "rank the steps alike for some variables and not for others";
  const std::string range = n == 1 ? fmt::format("Spearman {} for {}", num(rho[lo], 2), variables[lo])
                                   : fmt::format("Spearman from {} ({}) to {} ({}), mean {}", num(rho[lo], 2),
                                                 variables[lo], num(rho[hi], 2), variables[hi], num(sum / n, 2));
  return fmt::format("gradients and integrated gradients {} ({}; policy)", verdict, range);
}

std::string feature_attention_phrase(const std::vector<std::string>& variables, const std::vector<double>& mean) {
  const auto [lo, hi] = std::minmax_element(mean.begin(), mean.end());
  if (*hi - *lo < 0.05)
    return fmt::format("its feature attention is flat (every variable's mean weight is {:.2f} to {:.2f}), so it "
                       "singles out no variable",
                       *lo, *hi);
  return fmt::format("its feature attention favours {} (mean weight {:.2f}, against {:.2f} for {})",
                     variables[hi - mean.begin()], *hi, *lo, variables[lo - mean.begin()]);
}

std::string argmax_name(const std::vector<std::string>& names, const std::vector<double>& v) {
  return names[std::max_element(v.begin(), v.end()) - v.begin()];
}

double correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const Eigen::VectorXd x = a.array() - a.mean(), y = b.array() - b.mean();
  const double d = std::sqrt(x.squaredNorm() * y.squaredNorm());
  return d > 0 ? x.dot(y) / d : 0.0;
}

Matrix matrix(const std::vector<float>& v, int64_t rows, int64_t cols) {
  return from_rows(v.data(), rows, cols);
}

std::pair<int64_t, int64_t> first_episode(const Recording& r) {
  int64_t end = 0;
  while (end < r.steps && r.episode[end] == r.episode[0]) ++end;
  return {0, end};
}

double window_sum(const std::vector<float>& map, const Recording& r, int64_t i, int64_t j) {
  double sum = 0;
  for (int64_t k = 0; k < r.window; ++k) sum += std::abs(map[(i * r.window + k) * r.features + j]);
  return sum;
}

void Output::write(const std::string& name, const std::string& text) {
  io::write_file_atomic(dir_ + "/" + name, text);
  written.push_back(name);
}

void Output::tables(const std::string& stem, const Table& t, const nlohmann::json& j) {
  write(stem + ".json", j.dump(1) + "\n");
  write(stem + ".csv", t.csv());
  write(stem + ".md", t.md());
}

std::string steps_csv(const Recording& r) {
  const int64_t f = r.features, t = r.window, a = r.actions;
  std::string h = "episode,step";
  for (const auto& v : r.variables) h += ",obs_" + v;
  for (const auto& v : r.variables) h += ",norm_" + v;
  for (const auto& v : r.truth_variables) h += ",state_" + v.name;
  if (r.continuous) {  // the values applied, then the policy's mean (docs/continuous.md)
    for (const auto& n : r.action_names) h += ",action_" + n;
    for (const auto& n : r.action_names) h += ",mean_" + n;
  } else {
    h += ",action";
    for (int64_t k = 0; k < a; ++k) h += fmt::format(",prob_{}", k);
  }
  h += ",value";
  const bool att = !r.actor_temporal.empty();
  if (att) {
    for (const char* who : {"actor", "critic"}) {
      for (int64_t k = 0; k < t; ++k) h += fmt::format(",{}_temporal_{}", who, k);
      for (const auto& v : r.variables) h += fmt::format(",{}_feature_{}", who, v);
    }
  }
  const std::vector<std::pair<std::string, const std::vector<float>*>> sal = {
      {"saliency_grad_policy", &r.grad_policy},
      {"saliency_grad_value", &r.grad_value},
      {"saliency_ig_policy", &r.ig_policy},
      {"saliency_ig_value", &r.ig_value}};
  for (const auto& [name, v] : sal)
    if (!v->empty())
      for (const auto& var : r.variables) h += "," + name + "_" + var;
  for (const auto& [path, hs] : r.hidden)
    for (int64_t k = 0; k < r.hidden_size.at(path); ++k) h += fmt::format(",hidden_{}_{}", path, k);
  std::string s = h + "\n";
  s.reserve(static_cast<size_t>(r.steps) * 800);
  for (int64_t i = 0; i < r.steps; ++i) {
    s += fmt::format("{},{}", r.episode[i], r.step[i]);
    for (int64_t j = 0; j < f; ++j) s += fmt::format(",{:.9g}", r.raw[i * f + j]);
    for (int64_t j = 0; j < f; ++j) s += fmt::format(",{:.7g}", r.normalized[i * f + j]);
    const size_t g = r.truth_variables.size();
    for (size_t j = 0; j < g; ++j) s += fmt::format(",{:.17g}", r.truth[i * g + j]);
    if (r.continuous) {
      for (int64_t k = 0; k < a; ++k) s += fmt::format(",{:.6g}", r.action_values[i * a + k]);
      for (int64_t k = 0; k < a; ++k) s += fmt::format(",{:.6g}", r.mean[i * a + k]);
    } else {
      s += fmt::format(",{}", r.action[i]);
      for (int64_t k = 0; k < a; ++k) s += fmt::format(",{:.6g}", r.probs[i * a + k]);
    }
    s += fmt::format(",{:.6g}", r.value[i]);
    if (att) {
      auto add = [&](const std::vector<float>& v, int64_t w) {
        for (int64_t k = 0; k < w; ++k) s += fmt::format(",{:.5g}", v[i * w + k]);
      };
      add(r.actor_temporal, t);
      add(r.actor_feature, f);
      add(r.critic_temporal, t);
      add(r.critic_feature, f);
    }
    for (const auto& [name, v] : sal) {
      if (v->empty()) continue;
      for (int64_t j = 0; j < f; ++j) s += fmt::format(",{:.5g}", window_sum(*v, r, i, j));
    }
    for (const auto& [path, hs] : r.hidden) {
      const int64_t w = r.hidden_size.at(path);
      for (int64_t k = 0; k < w; ++k) s += fmt::format(",{:.5g}", hs[i * w + k]);
    }
    s += "\n";
  }
  return s;
}

}  // namespace exac::explain
