#include "src/explain/sanity.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <set>

#include "src/common/rng.hpp"
#include "src/common/parallel.hpp"
#include "src/explain/analysis.hpp"

namespace exac::explain {
namespace {

struct Targets {
  torch::Tensor policy, value;  // [B] per row: log pi(chosen | window), V(window)
};

// value_index >= 0 (continuous actions): the mean of that action value instead of log pi(chosen).
Targets targets(models::ActorCriticImpl& model, const torch::Tensor& x, const torch::Tensor& mask,
                const torch::Tensor& initial, const torch::Tensor& chosen, int64_t value_index) {
  const auto out = window_forward(model, x, mask, initial);
  if (value_index >= 0) return {out.logits.select(1, value_index), out.value};
  return {torch::log_softmax(out.logits, -1).gather(1, chosen.unsqueeze(1)).squeeze(1), out.value};
}

void store(std::vector<float>& out, int64_t offset, const torch::Tensor& t) {
  const torch::Tensor c = t.detach().to(torch::kFloat).contiguous();
  std::copy(c.data_ptr<float>(), c.data_ptr<float>() + c.numel(), out.begin() + offset);
}

// The module a parameter belongs to: its name without the last component.
std::string module_of(const std::string& param) { return param.substr(0, param.rfind('.')); }
std::string top_of(const std::string& param) { return param.substr(0, param.find('.')); }

uint64_t name_seed(uint64_t seed, const std::string& name) {
  uint64_t h = 1469598103934665603ULL ^ seed;  // FNV-1a over the name, from the seed
  for (unsigned char c : name) h = (h ^ c) * 1099511628211ULL;
  return h;
}

// Rows per pass over windows of `steps` steps: `rows` windows of up to 32
// steps, fewer over a long horizon (carried memory), so that a pass holds
// about as many window steps (the hand GRU keeps every step's gates in cache)
// and progress comes as often.
int64_t rows_per_pass(int64_t rows, int64_t steps, int64_t fewest) {
  constexpr int64_t kSteps = 32;
  return std::max<int64_t>(fewest, rows * kSteps / std::max(kSteps, steps));
}

// Rows [b, e) of a tensor that may be undefined (CheckInputs::initial of a window model).
torch::Tensor rows_of(const torch::Tensor& t, int64_t b, int64_t e) {
  return t.defined() ? t.slice(0, b, e) : t;
}

}  // namespace

models::PolicyOutput window_forward(models::ActorCriticImpl& model, const torch::Tensor& windows,
                                    const torch::Tensor& masks, const torch::Tensor& initial) {
  if (!initial.defined()) return model.forward(windows, masks);
  const int64_t b = windows.size(0), t = windows.size(1);
  // Time-major; an episode's first step is the first real position after a masked one.
  const torch::Tensor obs = windows.transpose(0, 1).contiguous();
  const torch::Tensor real = masks.transpose(0, 1);
  const torch::Tensor before = torch::cat({torch::ones({1, b}, real.options()), real.slice(0, 0, t - 1)});
  const torch::Tensor starts = real * (1 - before);
  // Masked steps (before the episode began) feed zeros into a state that the start then resets.
  return model.forward_sequence_last(obs * real.unsqueeze(-1), starts, initial);
}

void saliency_rows(models::ActorCriticImpl& model, const CheckInputs& in, int64_t begin, int64_t end,
                   const SaliencyOptions& o, SaliencyMaps& out, const std::function<void(int64_t)>& on_rows) {
  // Only the window's gradient is wanted: with the parameters frozen,
  // autograd and the heads' own backward skip the weights' gradients (the
  // window's gradient is computed by the same operations either way).
  struct Frozen {
    std::vector<torch::Tensor> params;
    std::vector<bool> was;
    explicit Frozen(models::ActorCriticImpl& m) : params(m.parameters()) {
      for (auto& p : params) was.push_back(p.requires_grad()), p.requires_grad_(false);
    }
    ~Frozen() {
      for (size_t j = 0; j < params.size(); ++j) params[j].requires_grad_(was[j]);
    }
  } frozen(model);
  const int64_t steps = in.windows.size(1), tf = steps * in.windows.size(2);
  const int64_t chunk = rows_per_pass(512, steps, 16);
  for (int64_t b = begin; b < end; b += chunk) {
    const int64_t e = std::min(end, b + chunk);
    const torch::Tensor x = in.windows.slice(0, b, e), m = in.masks.slice(0, b, e), a = in.chosen.slice(0, b, e);
    const torch::Tensor h0 = rows_of(in.initial, b, e);
    if (o.gradients) {
      const torch::Tensor xg = x.clone().requires_grad_(true);
      const Targets t = targets(model, xg, m, h0, a, in.value_index);
      const auto gp = torch::autograd::grad({t.policy.sum()}, {xg}, {}, /*retain_graph=*/true)[0];
      const auto gv = torch::autograd::grad({t.value.sum()}, {xg})[0];
      store(out.grad_policy, b * tf, gp.abs());
      store(out.grad_value, b * tf, gv.abs());
    }
    if (o.integrated) {
      // Integrated gradients from the zero window (the normalised mean state),
      // midpoint rule: x * mean_k grad f(alpha_k x), alpha_k = (k - 0.5) / m.
      torch::Tensor sp = torch::zeros_like(x), sv = torch::zeros_like(x);
      for (int k = 1; k <= o.ig_steps; ++k) {
        const double alpha = (k - 0.5) / o.ig_steps;
        const torch::Tensor xa = (x * alpha).requires_grad_(true);
        const Targets t = targets(model, xa, m, h0, a, in.value_index);
        sp += torch::autograd::grad({t.policy.sum()}, {xa}, {}, /*retain_graph=*/true)[0];
        sv += torch::autograd::grad({t.value.sum()}, {xa})[0];
      }
      store(out.ig_policy, b * tf, x * sp / o.ig_steps);
      store(out.ig_value, b * tf, x * sv / o.ig_steps);
    }
    if (on_rows) on_rows(e - b);
  }
}

std::vector<CascadeStage> cascade(models::ActorCriticImpl& model) {
  // Modules in registration order, per head and per kind of encoder module.
  std::map<std::string, std::vector<std::string>> head_modules;  // head -> modules, in order
  std::vector<std::string> kinds;                               // encoder kinds, in order
  std::map<std::string, std::vector<std::string>> params_of;    // module or kind -> params
  std::map<std::string, std::set<std::string>> kind_modules;
  for (const auto& item : model.named_parameters(/*recurse=*/true)) {
    const std::string& name = item.key();
    const std::string top = top_of(name), module = module_of(name);
    if (top == "actor" || top == "critic") {
      auto& list = head_modules[top];
      if (std::find(list.begin(), list.end(), module) == list.end()) list.push_back(module);
      params_of[module].push_back(name);
    } else {
      const auto cut = top.rfind('_');
      const std::string kind = cut == std::string::npos ? top : top.substr(cut + 1);
      if (std::find(kinds.begin(), kinds.end(), kind) == kinds.end()) kinds.push_back(kind);
      params_of["#" + kind].push_back(name);
      kind_modules[kind].insert(top);
    }
  }
  std::vector<CascadeStage> stages;
  size_t depth = 0;
  for (const auto& [head, modules] : head_modules) depth = std::max(depth, modules.size());
  for (size_t k = 0; k < depth; ++k) {
    CascadeStage s;
    for (const auto& [head, modules] : head_modules) {
      if (k >= modules.size()) continue;
      const std::string& m = modules[modules.size() - 1 - k];
      s.label += (s.label.empty() ? "" : ", ") + m;
      s.params.insert(s.params.end(), params_of[m].begin(), params_of[m].end());
    }
    stages.push_back(s);
  }
  for (auto it = kinds.rbegin(); it != kinds.rend(); ++it) {
    CascadeStage s;
    for (const auto& m : kind_modules[*it]) s.label += (s.label.empty() ? "" : ", ") + m;
    s.params = params_of["#" + *it];
    stages.push_back(s);
  }
  return stages;
}

void randomise(models::ActorCriticImpl& model, const std::vector<std::string>& params, uint64_t seed) {
  torch::NoGradGuard no_grad;
  auto named = model.named_parameters(/*recurse=*/true);
  for (const auto& name : params) {
    torch::Tensor* p = named.find(name);
    if (p == nullptr) throw std::logic_error("randomise: the model has no parameter '" + name + "'");
    const int64_t fan = p->dim() >= 2 ? p->size(1) : p->size(0);
    const double bound = 1.0 / std::sqrt(static_cast<double>(std::max<int64_t>(fan, 1)));
    auto gen = at::detail::createCPUGenerator(name_seed(seed, name));
    const torch::Tensor u = torch::rand(p->sizes(), gen, torch::TensorOptions().dtype(p->dtype()));
    p->copy_((u * 2 - 1) * bound);
  }
}

std::vector<RandomisationStage> randomisation_check(models::ActorCriticImpl& model, const CheckInputs& in,
                                                    const SaliencyMaps& trained,
                                                    const std::vector<CascadeStage>& stages,
                                                    const SaliencyOptions& o, uint64_t seed) {
  const int64_t s = in.windows.size(0), t = in.windows.size(1), f = in.windows.size(2);
  const std::vector<float> masks(in.masks.data_ptr<float>(), in.masks.data_ptr<float>() + s * t);
  std::vector<RandomisationStage> out(stages.size());
  const int threads = static_cast<int>(std::max<int64_t>(1, std::min<int64_t>(o.threads, stages.size())));
  run_parallel(threads, [&](int64_t lane) {
    at::set_num_threads(1);
    for (size_t k = lane; k < stages.size(); k += threads) {
      auto net = models::copy_model(model);
      net->eval();
      for (size_t j = 0; j <= k; ++j) randomise(*net, stages[j].params, seed);
      SaliencyMaps maps;
      const size_t n = static_cast<size_t>(s * t * f);
      if (o.gradients) maps.grad_policy.assign(n, 0.f), maps.grad_value.assign(n, 0.f);
      if (o.integrated) maps.ig_policy.assign(n, 0.f), maps.ig_value.assign(n, 0.f);
      saliency_rows(*net, in, 0, s, o, maps);
      auto corr = [&](const std::vector<float>& a, const std::vector<float>& b) {
        RankAgreement g{std::numeric_limits<double>::quiet_NaN(), 0};
        if (!a.empty()) g.rho = mean_rank_correlation(a, b, masks, s, t, f, &g.steps);
        return g;
      };
      out[k] = {stages[k].label, corr(trained.grad_policy, maps.grad_policy),
                corr(trained.grad_value, maps.grad_value), corr(trained.ig_policy, maps.ig_policy),
                corr(trained.ig_value, maps.ig_value)};
    }
  });
  return out;
}

std::vector<int64_t> deletion_points(int64_t inputs) {
  std::vector<int64_t> k;
  if (inputs <= kMaxDeletionPoints) {
    for (int64_t j = 1; j <= inputs; ++j) k.push_back(j);
    return k;
  }
  for (int64_t j = 0; j < kMaxDeletionPoints; ++j)  // distinct: the step (inputs - 1) / (P - 1) exceeds 1
    k.push_back(1 +
                static_cast<int64_t>(std::llround(static_cast<double>(j) * static_cast<double>(inputs - 1) /
                                                  static_cast<double>(kMaxDeletionPoints - 1))));
  return k;
}

std::vector<DeletionCurve> deletion_curves(
    models::ActorCriticImpl& model, const CheckInputs& in,
    const std::vector<std::pair<std::string, const std::vector<float>*>>& rankings,
    const std::vector<float>& replacement, uint64_t seed, const std::function<void()>& on_curve) {
  const int64_t s = in.windows.size(0), t = in.windows.size(1), f = in.windows.size(2), tf = t * f;
  const torch::Tensor windows = in.windows.contiguous(), masks = in.masks.contiguous();
  const float* w = windows.data_ptr<float>();
  const float* m = masks.data_ptr<float>();
  const bool continuous = in.value_index >= 0;
  // An unbounded Box (a user's environment) has no range: changes are then in action units.
  const double range = std::isfinite(in.high - in.low) && in.high > in.low ? in.high - in.low : 1.0;
  const int64_t* chosen = continuous ? nullptr : in.chosen.data_ptr<int64_t>();
  // Probabilities of every window in `batch` [R, T, F] whose masks are rows `of` of the inputs
  // (continuous actions: the applied value, [R, 1]).
  auto probabilities = [&](const std::vector<float>& batch, const std::vector<int64_t>& of) {
    torch::NoGradGuard no_grad;
    const int64_t r = static_cast<int64_t>(of.size());
    const torch::Tensor x = torch::from_blob(const_cast<float*>(batch.data()), {r, t, f});
    const torch::Tensor idx = torch::from_blob(const_cast<int64_t*>(of.data()), {r}, torch::kLong);
    const torch::Tensor mk = masks.index_select(0, idx);
    const torch::Tensor h0 = in.initial.defined() ? in.initial.index_select(0, idx) : in.initial;
    std::vector<torch::Tensor> parts;
    const int64_t chunk = rows_per_pass(1024, t, 32);
    for (int64_t b = 0; b < r; b += chunk) {
      const int64_t e = std::min(r, b + chunk);
      const torch::Tensor logits =
          window_forward(model, x.slice(0, b, e), mk.slice(0, b, e), rows_of(h0, b, e)).logits;
      parts.push_back(continuous ? logits.select(1, in.value_index).unsqueeze(1).clamp(in.low, in.high)
                                 : torch::softmax(logits, -1));
    }
    return torch::cat(parts).contiguous();
  };
  std::vector<int64_t> rows(s);
  std::iota(rows.begin(), rows.end(), 0);
  const std::vector<float> original(w, w + s * tf);
  const torch::Tensor p0 = probabilities(original, rows);
  const int64_t a = p0.size(1);
  // Each ranking's order of the real entries of each row.
  std::vector<std::pair<std::string, std::vector<std::vector<int64_t>>>> orders;
  auto real_entries = [&](int64_t i) {
    std::vector<int64_t> e;
    for (int64_t k = 0; k < tf; ++k)
      if (m[i * t + k / f] != 0.f) e.push_back(k);
    return e;
  };
  for (const auto& [name, map] : rankings) {
    std::vector<std::vector<int64_t>> per(s);
    for (int64_t i = 0; i < s; ++i) {
      per[i] = real_entries(i);
      const float* v = map->data() + i * tf;
      std::stable_sort(per[i].begin(), per[i].end(),
                       [&](int64_t x, int64_t y) { return std::abs(v[x]) > std::abs(v[y]); });
    }
    orders.emplace_back(name, std::move(per));
  }
  {
    Rng rng(seed);
    std::vector<std::vector<int64_t>> per(s);
    for (int64_t i = 0; i < s; ++i) {
      per[i] = real_entries(i);
      for (int64_t k = static_cast<int64_t>(per[i].size()) - 1; k > 0; --k)  // Fisher-Yates
        std::swap(per[i][k], per[i][static_cast<int64_t>(rng.uniform() * (k + 1)) % (k + 1)]);
    }
    orders.emplace_back("random", std::move(per));
  }
  std::vector<DeletionCurve> curves;
  const float* q0 = p0.data_ptr<float>();
  const std::vector<int64_t> points = deletion_points(tf);
  const auto np = static_cast<int64_t>(points.size());
  for (const auto& [name, per] : orders) {
    // Every point at once: rows j * S + i hold row i with its top points[j] replaced.
    std::vector<float> batch(static_cast<size_t>(np * s * tf));
    std::vector<int64_t> of(static_cast<size_t>(np * s));
    for (int64_t j = 0; j < np; ++j)
      for (int64_t i = 0; i < s; ++i) {
        float* dst = batch.data() + (j * s + i) * tf;
        std::copy(w + i * tf, w + (i + 1) * tf, dst);
        const int64_t replaced = std::min<int64_t>(points[j], per[i].size());
        for (int64_t e = 0; e < replaced; ++e) dst[per[i][e]] = replacement[per[i][e] % f];
        of[j * s + i] = i;
      }
    const torch::Tensor p = probabilities(batch, of);
    const float* q = p.data_ptr<float>();
    DeletionCurve c{name, points, std::vector<double>(np, 0.0), std::vector<double>(np, 0.0), 0, 0};
    for (int64_t k = 0; k < np; ++k) {
      for (int64_t i = 0; i < s; ++i) {
        const float* row = q + (k * s + i) * a;
        if (continuous) {
          const double change = std::abs(static_cast<double>(row[0]) - q0[i]) / range;
          c.flips[k] += change > 0.1 ? 1.0 / s : 0.0;
          c.drop[k] += change / s;
          continue;
        }
        const int64_t best = std::max_element(row, row + a) - row;
        const int64_t before = std::max_element(q0 + i * a, q0 + (i + 1) * a) - (q0 + i * a);
        c.flips[k] += best != before ? 1.0 / s : 0.0;
        c.drop[k] += (q0[i * a + chosen[i]] - row[chosen[i]]) / s;
      }
      c.flip_area += c.flips[k] / static_cast<double>(np);
      c.drop_area += c.drop[k] / static_cast<double>(np);
    }
    curves.push_back(std::move(c));
    if (on_curve) on_curve();
  }
  return curves;
}

}  // namespace exac::explain
