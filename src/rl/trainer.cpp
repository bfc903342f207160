#include "src/rl/trainer.hpp"

#include <ATen/autocast_mode.h>
#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <deque>
#include <exception>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>
#include <thread>

#include "envs/vector_env.hpp"
#include "models/actor_critic.hpp"
#include "src/io/files.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/evaluate.hpp"
#include "src/rl/returns.hpp"
#include "src/rl/window.hpp"
#include "src/stats/stats.hpp"
#include "src/version.hpp"

namespace exac::rl {
namespace {

using Clock = std::chrono::steady_clock;
// Periodic evaluation: episode i is seeded base + seed * 1000 + i, apart from
// training seeds (seed + env) and from `exac evaluate`'s default (1000000 + i),
// so that choosing best.pt does not bias a later evaluation.
constexpr uint64_t kEvalSeedBase = 500000;
constexpr uint64_t kDropoutStream = 0xd20b0a7ULL;  // dropout generator: seed ^ this
constexpr size_t kRecentWindow = 20;
constexpr uint64_t kSwitchSeedBase = 700000;  // mode comparisons: base + seed*1000 + i

torch::Device device_of(const io::Config& c) {
  if (c.train.device == "cuda") {
    if (!torch::cuda::is_available())
      throw io::UsageError(
          "train.device = cuda, but CUDA is not available (this LibTorch build has no CUDA support or no GPU "
          "is visible)");
    return torch::Device(torch::kCUDA);
  }
  return torch::Device(torch::kCPU);
}

nlohmann::json rng_to_json(const envs::Rng::State& s) {
  return {
      {"s", std::vector<uint64_t>(s.s.begin(), s.s.end())}, {"has_spare", s.has_spare}, {"spare", s.spare}};
}
envs::Rng::State rng_from_json(const nlohmann::json& j) {
  envs::Rng::State s;
  const auto words = j.at("s").get<std::vector<uint64_t>>();
  if (words.size() != 4) throw std::runtime_error("rng state must have 4 words");
  std::copy(words.begin(), words.end(), s.s.begin());
  s.has_spare = j.at("has_spare").get<bool>();
  s.spare = j.at("spare").get<double>();
  return s;
}

// Autocast for mixed precision: bf16 on CPU, fp16 on CUDA (PLATFORM.md).
class AutocastScope {
 public:
  AutocastScope(bool enabled, const torch::Device& device) : enabled_(enabled), cuda_(device.is_cuda()) {
    if (!enabled_) return;
    if (cuda_) {
      at::autocast::set_enabled(true);
    } else {
      at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
      at::autocast::set_cpu_enabled(true);
    }
  }
  ~AutocastScope() {
    if (!enabled_) return;
    if (cuda_)
      at::autocast::set_enabled(false);
    else
      at::autocast::set_cpu_enabled(false);
    at::autocast::clear_cache();
  }
  AutocastScope(const AutocastScope&) = delete;
  AutocastScope& operator=(const AutocastScope&) = delete;

 private:
  bool enabled_, cuda_;
};

struct LossTerms {
  torch::Tensor policy, value, entropy;
};

struct Minibatch {
  torch::Tensor windows, masks, actions, advantages, returns, logp, values;
  Minibatch slice(int64_t start, int64_t length) const {
    return {windows.narrow(0, start, length), masks.narrow(0, start, length),
            actions.narrow(0, start, length), advantages.narrow(0, start, length),
            returns.narrow(0, start, length), logp.narrow(0, start, length),
            values.narrow(0, start, length)};
  }
};

}  // namespace

struct Trainer::Impl {
  io::Config cfg;
  envs::EnvSettings env;
  torch::Device device{torch::kCPU};
  std::shared_ptr<models::ActorCriticImpl> model;
  std::unique_ptr<torch::optim::Adam> optimizer;
  std::unique_ptr<envs::VectorEnv> venv;
  at::Generator dropout_generator;  // the model's dropout, never the global generator
  std::vector<std::shared_ptr<models::ActorCriticImpl>> replicas;  // data-parallel update workers
  std::vector<at::Generator> replica_generators;
  envs::RunningNormalizer normalizer;
  ObservationWindow window;
  envs::Rng rng;
  std::vector<double> ep_return;
  std::vector<int64_t> ep_length;
  std::deque<double> recent;
  Progress progress;
  int64_t next_eval = 0;
  int64_t next_switch = 0;
  double loss_scale = 65536.0;  // CUDA fp16: dynamic loss scale
  int64_t good_steps = 0;       // CUDA fp16: steps since the scale last changed
  double wall_offset = 0.0;
  Clock::time_point started = Clock::now();
  std::vector<TrainerSink*> sinks;
  int obs_size = 4;
  int num_envs = 1;
  int win = 1;  // window length

  // Rollout storage, time-major [steps, N] (windows [steps, N, T, F]).
  std::vector<float> windows, masks, values, next_values, rewards, advantages, returns, logp_old;
  std::vector<int64_t> actions;
  std::vector<uint8_t> terminated, ended;

  double wall() const { return wall_offset + std::chrono::duration<double>(Clock::now() - started).count(); }
  bool switching() const { return model->switchable_modes().size() == 2 && model->mode() != "dual"; }
  std::string inactive_mode() const {
    const auto modes = model->switchable_modes();
    return modes[0] == model->mode() ? modes[1] : modes[0];
  }

  void build(const io::Config& config) {
    cfg = config;
    cfg.validate();
    env = cfg.env.resolve();
    device = device_of(cfg);
    at::set_num_threads(static_cast<int>(cfg.train.threads));
    torch::manual_seed(static_cast<uint64_t>(cfg.train.seed));
    model = models::make_model(model_spec(cfg, env));
    model->to(device);
    model->train();
    dropout_generator =
        at::detail::createCPUGenerator(static_cast<uint64_t>(cfg.train.seed) ^ kDropoutStream);
    if (!device.is_cuda()) model->set_generator(dropout_generator);  // CUDA dropout uses CUDA's generator
    optimizer =
        std::make_unique<torch::optim::Adam>(model->parameters(), torch::optim::AdamOptions(cfg.train.lr));
    make_replicas();
    num_envs = cfg.train.algorithm == "episodic" ? 1 : static_cast<int>(cfg.train.num_envs);
    venv = std::make_unique<envs::VectorEnv>(env, num_envs, static_cast<uint64_t>(cfg.train.seed));
    obs_size = venv->observation_size();
    win = static_cast<int>(model->window_length());
    window = ObservationWindow(num_envs, win, obs_size);
    normalizer = envs::RunningNormalizer(obs_size);
    rng = envs::Rng(static_cast<uint64_t>(cfg.train.seed) ^ kSamplingStream);
    ep_return.assign(num_envs, 0.0);
    ep_length.assign(num_envs, 0);
    progress.target_episodes = cfg.train.episodes;
    next_eval = cfg.train.eval_every;
    next_switch = cfg.train.switch_every;
  }

  void make_replicas() {
    replicas.clear();
    replica_generators.clear();
    for (int64_t k = 1; k < cfg.train.update_threads; ++k) {
      auto r = models::copy_model(*model);
      r->to(device);
      r->train();
      replica_generators.push_back(at::detail::createCPUGenerator(
          (static_cast<uint64_t>(cfg.train.seed) ^ kDropoutStream) + 7919 * static_cast<uint64_t>(k)));
      if (!device.is_cuda()) r->set_generator(replica_generators.back());
      replicas.push_back(r);
    }
  }

  void fresh_start() { venv->reset(); }

  void prepare(const float* raw, float* out, int rows, bool update_stats) {
    if (env.normalize) {
      if (update_stats) normalizer.update(raw, rows);
      normalizer.normalize(raw, out, rows);
    } else {
      std::copy(raw, raw + static_cast<size_t>(rows) * obs_size, out);
    }
  }

  // windows: [rows, T, F], masks: [rows, T] (host memory, not copied on CPU)
  models::PolicyOutput forward(float* win_data, float* mask_data, int64_t rows,
                               const std::string& mode = "") {
    const torch::Tensor x = torch::from_blob(win_data, {rows, win, obs_size}).to(device);
    const torch::Tensor m = torch::from_blob(mask_data, {rows, win}).to(device);
    return mode.empty() ? model->forward(x, m) : model->forward_mode(x, m, mode);
  }

  void finish_episode(int i) {
    ++progress.episodes;
    EpisodeRecord rec{progress.episodes, progress.env_steps, ep_return[i], ep_length[i], wall(),
                      model->mode()};
    recent.push_back(ep_return[i]);
    if (recent.size() > kRecentWindow) recent.pop_front();
    ep_return[i] = 0.0;
    ep_length[i] = 0;
    for (auto* s : sinks) s->on_episode(rec);
  }

  // Collects up to max_steps steps of every env (episodic: until env 0's
  // episode ends). Returns the number of steps.
  int64_t collect(int64_t max_steps, bool until_episode_end) {
    torch::NoGradGuard no_grad;
    model->eval();  // act without dropout; updates run in training mode
    const int n = num_envs, f = obs_size, w = win;
    const size_t per_step = static_cast<size_t>(n) * w * f;
    windows.resize(max_steps * per_step);
    masks.resize(static_cast<size_t>(max_steps) * n * w);
    for (auto* v : {&values, &next_values, &rewards, &logp_old}) v->resize(max_steps * n);
    actions.resize(max_steps * n);
    terminated.resize(max_steps * n);
    ended.resize(max_steps * n);
    std::vector<int> act(n);
    std::vector<float> norm(static_cast<size_t>(n) * f), peek_w(per_step), peek_m(static_cast<size_t>(n) * w);
    std::vector<int> truncated_envs;
    int64_t t = 0;
    for (; t < max_steps; ++t) {
      prepare(venv->observations(), norm.data(), n, /*update_stats=*/true);
      window.push_all(norm.data());
      float* wslot = windows.data() + t * per_step;
      float* mslot = masks.data() + static_cast<size_t>(t) * n * w;
      std::copy(window.data(), window.data() + per_step, wslot);
      std::copy(window.mask(), window.mask() + static_cast<size_t>(n) * w, mslot);
      const auto out = forward(wslot, mslot, n);
      const torch::Tensor probs = torch::softmax(out.logits, -1).to(torch::kCPU).contiguous();
      const torch::Tensor v = out.value.to(torch::kCPU).contiguous();
      std::copy(v.data_ptr<float>(), v.data_ptr<float>() + n, values.begin() + t * n);
      sample_actions(probs.data_ptr<float>(), n, envs::kNumActions, rng, act.data());
      venv->step(act.data());
      progress.env_steps += n;
      truncated_envs.clear();
      bool episode0_ended = false;
      const float* p = probs.data_ptr<float>();
      for (int i = 0; i < n; ++i) {
        const int64_t k = t * n + i;
        actions[k] = act[i];
        logp_old[k] = std::log(std::max(p[i * envs::kNumActions + act[i]], 1e-30f));
        rewards[k] = venv->rewards()[i];
        terminated[k] = venv->terminated(i);
        ended[k] = venv->ended(i);
        next_values[k] = 0.0f;
        ep_return[i] += rewards[k];
        ep_length[i] += 1;
        if (ended[k]) {
          if (venv->truncated(i) && !venv->terminated(i)) truncated_envs.push_back(i);
          if (i == 0) episode0_ended = true;
          finish_episode(i);
        }
      }
      if (!truncated_envs.empty()) {
        // Bootstrap truncated episodes from V(final observation), never terminated ones.
        const int m = static_cast<int>(truncated_envs.size());
        for (int j = 0; j < m; ++j) {
          const int i = truncated_envs[j];
          std::vector<float> fin(f);
          prepare(venv->final_observation(i), fin.data(), 1, /*update_stats=*/false);
          window.peek(i, fin.data(), peek_w.data() + static_cast<size_t>(j) * w * f,
                      peek_m.data() + static_cast<size_t>(j) * w);
        }
        const torch::Tensor fv = forward(peek_w.data(), peek_m.data(), m).value.to(torch::kCPU).contiguous();
        for (int j = 0; j < m; ++j) next_values[t * n + truncated_envs[j]] = fv.data_ptr<float>()[j];
      }
      for (int i = 0; i < n; ++i)
        if (venv->ended(i)) window.reset(i);  // the next push is the new episode's first observation
      if (until_episode_end && episode0_ended) {
        ++t;
        break;
      }
    }
    const int64_t steps = t;
    for (int64_t s = 0; s + 1 < steps; ++s)
      for (int i = 0; i < n; ++i)
        if (!ended[s * n + i]) next_values[s * n + i] = values[(s + 1) * n + i];
    prepare(venv->observations(), norm.data(), n, /*update_stats=*/false);
    for (int i = 0; i < n; ++i)
      window.peek(i, norm.data() + static_cast<size_t>(i) * f, peek_w.data() + static_cast<size_t>(i) * w * f,
                  peek_m.data() + static_cast<size_t>(i) * w);
    const torch::Tensor lv = forward(peek_w.data(), peek_m.data(), n).value.to(torch::kCPU).contiguous();
    for (int i = 0; i < n; ++i)
      if (!ended[(steps - 1) * n + i]) next_values[(steps - 1) * n + i] = lv.data_ptr<float>()[i];
    model->train();
    return steps;
  }

  // Policy, value and entropy terms on a batch. a2c/episodic: plain policy
  // gradient (eq. 23); ppo, and any path that did not act: the clipped
  // surrogate with ratio pi / pi_behaviour, i.e. clipped importance weights.
  LossTerms loss_terms(const models::PolicyOutput& out, const torch::Tensor& act, const torch::Tensor& adv,
                       const torch::Tensor& ret, const torch::Tensor& old_logp,
                       const torch::Tensor& old_value, bool clipped) const {
    const torch::Tensor logits = out.logits.to(torch::kFloat);
    const torch::Tensor value = out.value.to(torch::kFloat);
    const torch::Tensor logp = torch::log_softmax(logits, -1);
    const torch::Tensor logp_a = logp.gather(1, act).squeeze(1);
    LossTerms t;
    t.entropy = -(logp.exp() * logp).sum(-1).mean();
    const double eps = cfg.train.clip_eps;
    if (clipped) {
      const torch::Tensor ratio = (logp_a - old_logp).exp();
      t.policy = -torch::min(ratio * adv, ratio.clamp(1.0 - eps, 1.0 + eps) * adv).mean();
    } else {
      t.policy = -(logp_a * adv).mean();
    }
    if (clipped && cfg.train.clip_value) {
      const torch::Tensor v_clip = old_value + (value - old_value).clamp(-eps, eps);
      t.value = torch::max((ret - value).pow(2), (ret - v_clip).pow(2)).mean();
    } else {
      t.value = (ret - value).pow(2).mean();  // eq. 24
    }
    return t;
  }

  // Forward and backward of one slice of a minibatch on `net`, the loss
  // scaled by `weight` (the slice's share of the minibatch). Returns the
  // active path's terms, weighted likewise.
  LossTerms backward_part(models::ActorCriticImpl& net, const Minibatch& mb, bool with_inactive,
                          const std::string& inactive, double weight, bool ppo) {
    torch::Tensor loss;
    LossTerms active;
    {
      AutocastScope autocast(cfg.train.amp, device);
      const auto out = net.forward(mb.windows, mb.masks);
      active = loss_terms(out, mb.actions, mb.advantages, mb.returns, mb.logp, mb.values, ppo);
      loss = active.policy + cfg.train.value_coef * active.value - cfg.train.entropy_coef * active.entropy;
      // The inactive path learns from every rollout too, off-policy: one
      // pass (the first epoch) of the clipped surrogate against the acting
      // path's probabilities, so switching to it can help.
      if (with_inactive) {
        const auto other = net.forward_mode(mb.windows, mb.masks, inactive);
        const LossTerms t =
            loss_terms(other, mb.actions, mb.advantages, mb.returns, mb.logp, mb.values, true);
        loss = loss + t.policy + cfg.train.value_coef * t.value - cfg.train.entropy_coef * t.entropy;
      }
    }
    loss = loss * weight;
    if (cfg.train.amp && device.is_cuda()) loss = loss * loss_scale;
    loss.backward();
    return {active.policy.detach() * weight, active.value.detach() * weight,
            active.entropy.detach() * weight};
  }

  // Clips and applies the gradients; returns their norm before clipping.
  double apply_step() {
    const double max_norm =
        cfg.train.max_grad_norm > 0 ? cfg.train.max_grad_norm : std::numeric_limits<double>::infinity();
    if (cfg.train.amp && device.is_cuda()) {
      // Dynamic loss scaling for fp16: unscale, skip the step on inf/nan.
      bool finite = true;
      for (auto& p : model->parameters()) {
        if (!p.grad().defined()) continue;
        p.mutable_grad().div_(loss_scale);
        finite = finite && torch::isfinite(p.grad()).all().item<bool>();
      }
      if (!finite) {
        loss_scale = std::max(1.0, loss_scale / 2);
        good_steps = 0;
        optimizer->zero_grad();
        return std::numeric_limits<double>::quiet_NaN();
      }
      if (++good_steps % 2000 == 0) loss_scale *= 2;
    }
    const double grad_norm = torch::nn::utils::clip_grad_norm_(model->parameters(), max_norm);
    optimizer->step();
    return grad_norm;
  }

  // Replicas for data-parallel updates: the model's parameters and mode.
  void sync_replicas() {
    torch::NoGradGuard no_grad;
    const auto mine = model->parameters();
    for (auto& r : replicas) {
      if (r->mode() != model->mode()) r->set_mode(model->mode());
      auto theirs = r->parameters();
      for (size_t j = 0; j < mine.size(); ++j) {
        theirs[j].copy_(mine[j]);
        theirs[j].mutable_grad() = torch::Tensor();
      }
    }
  }

  UpdateRecord update(int64_t steps) {
    const int n = num_envs;
    const int64_t rows = steps * n;
    const double lambda = cfg.train.algorithm == "episodic" ? 1.0 : cfg.train.gae_lambda;
    advantages.resize(rows);
    returns.resize(rows);
    gae(steps, n, cfg.train.gamma, lambda, rewards.data(), values.data(), next_values.data(),
        terminated.data(), ended.data(), advantages.data(), returns.data());
    double mean_r = 0, var_r = 0, mean_e = 0, var_e = 0;
    for (int64_t k = 0; k < rows; ++k) {
      mean_r += returns[k];
      mean_e += returns[k] - values[k];
    }
    mean_r /= rows;
    mean_e /= rows;
    for (int64_t k = 0; k < rows; ++k) {
      var_r += (returns[k] - mean_r) * (returns[k] - mean_r);
      const double e = returns[k] - values[k] - mean_e;
      var_e += e * e;
    }
    const double explained = var_r > 0 ? 1.0 - var_e / var_r : 0.0;
    if (cfg.train.normalize_advantages) zscore(advantages.data(), rows);

    const torch::Tensor all_w = torch::from_blob(windows.data(), {rows, win, obs_size}).to(device);
    const torch::Tensor all_m = torch::from_blob(masks.data(), {rows, win}).to(device);
    const torch::Tensor all_a = torch::from_blob(actions.data(), {rows, 1}, torch::kInt64).to(device);
    const torch::Tensor all_adv = torch::from_blob(advantages.data(), {rows}).to(device);
    const torch::Tensor all_ret = torch::from_blob(returns.data(), {rows}).to(device);
    const torch::Tensor all_lp = torch::from_blob(logp_old.data(), {rows}).to(device);
    const torch::Tensor all_v = torch::from_blob(values.data(), {rows}).to(device);

    const bool ppo = cfg.train.algorithm == "ppo";
    const int64_t epochs = ppo ? cfg.train.ppo_epochs : 1;
    const int64_t batches = ppo ? std::min<int64_t>(cfg.train.ppo_minibatches, rows) : 1;
    const bool train_inactive = switching();
    const std::string inactive = train_inactive ? inactive_mode() : "";
    UpdateRecord rec;
    int64_t count = 0;
    std::vector<int64_t> order(rows);
    std::iota(order.begin(), order.end(), 0);
    for (int64_t epoch = 0; epoch < epochs; ++epoch) {
      if (batches > 1)  // Fisher-Yates with the trainer's own generator (saved in checkpoints)
        for (int64_t k = rows - 1; k > 0; --k)
          std::swap(order[k], order[static_cast<int64_t>(rng.uniform() * static_cast<double>(k + 1))]);
      for (int64_t b = 0; b < batches; ++b) {
        const int64_t lo = b * rows / batches, hi = (b + 1) * rows / batches;
        torch::Tensor idx;
        if (batches > 1) idx = torch::from_blob(order.data() + lo, {hi - lo}, torch::kInt64).to(device);
        auto pick = [&](const torch::Tensor& x) { return batches > 1 ? x.index_select(0, idx) : x; };
        const Minibatch mb{pick(all_w),   pick(all_m),  pick(all_a), pick(all_adv),
                           pick(all_ret), pick(all_lp), pick(all_v)};
        const bool with_inactive = train_inactive && epoch == 0;
        // Data parallel over update_threads: each thread runs a slice of the
        // minibatch on its own replica; gradients are summed into the model's.
        const int64_t parts = std::min<int64_t>(1 + static_cast<int64_t>(replicas.size()), hi - lo);
        optimizer->zero_grad();
        std::vector<LossTerms> terms(parts);
        std::vector<std::exception_ptr> errors(parts);
        std::vector<std::thread> workers;
        auto run_part = [&](int64_t k) {
          try {
            if (k > 0) at::set_num_threads(static_cast<int>(cfg.train.threads));
            const int64_t from = k * (hi - lo) / parts, to = (k + 1) * (hi - lo) / parts;
            models::ActorCriticImpl& net = k == 0 ? *model : *replicas[k - 1];
            terms[k] = backward_part(net, mb.slice(from, to - from), with_inactive, inactive,
                                     static_cast<double>(to - from) / static_cast<double>(hi - lo), ppo);
          } catch (...) {
            errors[k] = std::current_exception();
          }
        };
        for (int64_t k = 1; k < parts; ++k) workers.emplace_back(run_part, k);
        run_part(0);
        for (auto& t : workers) t.join();
        for (const auto& e : errors)
          if (e) std::rethrow_exception(e);
        if (parts > 1) {
          torch::NoGradGuard no_grad;
          auto mine = model->parameters();
          for (int64_t k = 1; k < parts; ++k) {
            auto theirs = replicas[k - 1]->parameters();
            for (size_t j = 0; j < mine.size(); ++j)
              if (theirs[j].grad().defined()) {
                if (mine[j].grad().defined())
                  mine[j].mutable_grad().add_(theirs[j].grad());
                else
                  mine[j].mutable_grad() = theirs[j].grad().clone();
              }
          }
        }
        const double grad_norm = apply_step();
        if (!replicas.empty()) sync_replicas();
        for (const auto& t : terms) {
          rec.policy_loss += t.policy.item<double>();
          rec.value_loss += t.value.item<double>();
          rec.entropy += t.entropy.item<double>();
        }
        rec.grad_norm += grad_norm;
        ++count;
      }
    }
    ++progress.updates;
    rec.update = progress.updates;
    rec.env_steps = progress.env_steps;
    rec.policy_loss /= count;
    rec.value_loss /= count;
    rec.entropy /= count;
    rec.grad_norm /= count;
    rec.explained_variance = explained;
    return rec;
  }

  void evaluate_now() {
    const auto rewards_eval =
        play_episodes(*model, env.normalize ? &normalizer : nullptr, env, cfg.train.eval_episodes,
                      kEvalSeedBase + static_cast<uint64_t>(cfg.train.seed) * 1000, false, 0, device);
    const stats::Summary s = stats::summarize(rewards_eval);  // population std, as everywhere
    const double mean = s.mean;
    EvalRecord rec{progress.episodes, progress.env_steps, mean, s.std, mean > progress.best_eval};
    ++progress.evals;
    progress.last_eval = mean;
    if (rec.improved) progress.best_eval = mean;
    emit_eval(rec);
  }

  // Model-4: compare both modes on the same seeds, on two threads, each
  // with its own CPU copy of the model.
  void compare_modes() {
    const std::string current = model->mode(), other = inactive_mode();
    std::map<std::string, std::shared_ptr<models::ActorCriticImpl>> copies;
    for (const auto& mode : {current, other}) {
      auto c = models::copy_model(*model);
      c->to(torch::kCPU);
      c->set_mode(mode);
      copies[mode] = c;
    }
    const envs::RunningNormalizer frozen = normalizer;
    const bool normalize = env.normalize;
    const envs::EnvSettings settings = env;
    const ModeSwitcher switcher(cfg.train.switch_threshold, cfg.train.switch_episodes,
                                kSwitchSeedBase + static_cast<uint64_t>(cfg.train.seed) * 1000);
    const SwitchRecord rec = switcher.compare(
        progress.episodes, current, other, [&](const std::string& mode, uint64_t first, int64_t count) {
          const auto r = play_episodes(*copies.at(mode), normalize ? &frozen : nullptr, settings, count,
                                       first, false, 0, torch::Device(torch::kCPU));
          return std::accumulate(r.begin(), r.end(), 0.0) / static_cast<double>(r.size());
        });
    ++progress.comparisons;
    if (rec.switched) {
      model->set_mode(other);
      ++progress.switches;
    }
    for (auto* s : sinks) s->on_switch(rec);
  }

  void emit_eval(const EvalRecord& rec);
  Trainer* owner = nullptr;
};

void Trainer::Impl::emit_eval(const EvalRecord& rec) {
  for (auto* s : sinks) s->on_eval(rec, *owner);
}

Trainer::Trainer() : impl_(std::make_unique<Impl>()) { impl_->owner = this; }

Trainer::Trainer(io::Config config) : Trainer() {
  impl_->build(config);
  impl_->fresh_start();
}

Trainer::~Trainer() = default;

void Trainer::add_sink(TrainerSink* sink) { impl_->sinks.push_back(sink); }

void Trainer::set_target_episodes(int64_t episodes) {
  if (episodes <= 0) throw io::UsageError("train.episodes must be > 0, got " + std::to_string(episodes));
  impl_->progress.target_episodes = episodes;
  impl_->cfg.train.episodes = episodes;
}

const io::Config& Trainer::config() const { return impl_->cfg; }

Progress Trainer::progress() const {
  Progress p = impl_->progress;
  p.wall_s = impl_->wall();
  p.mode = impl_->model->mode();
  p.recent_mean = impl_->recent.empty() ? 0.0
                                        : std::accumulate(impl_->recent.begin(), impl_->recent.end(), 0.0) /
                                              impl_->recent.size();
  return p;
}

Trainer::Outcome Trainer::run(const std::atomic<bool>* stop) {
  auto& m = *impl_;
  m.started = Clock::now();
  const bool episodic = m.cfg.train.algorithm == "episodic";
  const int64_t max_steps = episodic ? m.env.options.max_episode_steps : m.cfg.train.n_steps;
  while (m.progress.episodes < m.progress.target_episodes) {
    if (stop != nullptr && stop->load()) return Outcome::kInterrupted;
    const int64_t steps = m.collect(max_steps, episodic);
    const UpdateRecord rec = m.update(steps);
    for (auto* s : m.sinks) s->on_update(rec);
    if (m.switching() && m.cfg.train.switch_every > 0 && m.progress.episodes >= m.next_switch) {
      while (m.next_switch <= m.progress.episodes) m.next_switch += m.cfg.train.switch_every;
      m.compare_modes();
    }
    bool reached = false;
    if (m.cfg.train.eval_every > 0 && m.progress.episodes >= m.next_eval) {
      while (m.next_eval <= m.progress.episodes) m.next_eval += m.cfg.train.eval_every;
      m.evaluate_now();
      reached = m.cfg.train.stop_reward > 0 && m.progress.last_eval >= m.cfg.train.stop_reward;
    }
    for (auto* s : m.sinks) s->on_iteration(*this);
    if (reached) return Outcome::kReachedStopReward;
  }
  return Outcome::kFinished;
}

uint32_t Trainer::parameters_crc() const {
  uint32_t crc = 0;
  for (const auto& p : impl_->model->parameters()) {
    const torch::Tensor c = p.detach().to(torch::kCPU).contiguous();
    crc = io::crc32(c.data_ptr(), c.numel() * c.element_size(), crc);
  }
  return crc;
}

void Trainer::save_checkpoint(const std::string& path) const {
  const auto& m = *impl_;
  nlohmann::json h;
  h["exac_version"] = kVersion;
  h["config"] = nlohmann::json::parse(io::to_json(m.cfg));
  h["model"] = {
      {"kind", m.cfg.model.kind}, {"mode", m.model->mode()}, {"parameters", describe_parameters(*m.model)}};
  h["normalizer"] = normalizer_to_json(m.normalizer);
  const Progress p = progress();
  h["counters"] = {{"episodes", p.episodes},
                   {"env_steps", p.env_steps},
                   {"updates", p.updates},
                   {"evals", p.evals},
                   {"target_episodes", p.target_episodes},
                   {"wall_s", p.wall_s},
                   {"best_eval", p.best_eval},
                   {"last_eval", p.last_eval},
                   {"next_eval", m.next_eval},
                   {"next_switch", m.next_switch},
                   {"switches", p.switches},
                   {"comparisons", p.comparisons},
                   {"loss_scale", m.loss_scale},
                   {"good_steps", m.good_steps}};
  h["window"] = {{"data", m.window.data_vector()}, {"mask", m.window.mask_vector()}};
  h["recent_rewards"] = std::vector<double>(m.recent.begin(), m.recent.end());
  h["sampling_rng"] = rng_to_json(m.rng.state());
  nlohmann::json envs_json = nlohmann::json::array();
  for (const auto& s : m.venv->states())
    envs_json.push_back({{"physical", std::vector<double>(s.physical.begin(), s.physical.end())},
                         {"steps", s.steps},
                         {"episodes", s.episodes},
                         {"frequency", s.frequency},
                         {"needs_reset", s.needs_reset},
                         {"rng", rng_to_json(s.rng)}});
  h["envs"] = envs_json;
  const float* o = m.venv->observations();
  h["observations"] = std::vector<double>(o, o + m.num_envs * m.obs_size);
  h["episode_returns"] = m.ep_return;
  h["episode_lengths"] = m.ep_length;

  torch::serialize::OutputArchive archive, model_archive, optimizer_archive;
  m.model->save(model_archive);
  m.optimizer->save(optimizer_archive);
  archive.write("model", model_archive);
  archive.write("optimizer", optimizer_archive);
  archive.write("torch_rng", at::detail::getDefaultCPUGenerator().get_state());
  archive.write("dropout_rng", m.dropout_generator.get_state());
  for (size_t k = 0; k < m.replica_generators.size(); ++k)
    archive.write("dropout_rng_" + std::to_string(k + 1), m.replica_generators[k].get_state());
  std::ostringstream payload;
  archive.save_to(payload);
  io::write_file_atomic(path, io::encode_checkpoint({h.dump(), payload.str()}));
}

std::unique_ptr<Trainer> Trainer::resume(const std::string& checkpoint_path) {
  LoadedCheckpoint ck = load_checkpoint(checkpoint_path);
  std::unique_ptr<Trainer> t(new Trainer());
  auto& m = *t->impl_;
  auto fail = [&](const std::string& what) {
    throw std::runtime_error("checkpoint '" + checkpoint_path + "': " + what);
  };
  try {
    m.build(ck.config);
    m.model = ck.model;
    m.model->to(m.device);
    m.model->train();
    m.optimizer = std::make_unique<torch::optim::Adam>(m.model->parameters(),
                                                       torch::optim::AdamOptions(m.cfg.train.lr));
    torch::serialize::InputArchive optimizer_archive;
    ck.archive.read("optimizer", optimizer_archive);
    m.optimizer->load(optimizer_archive);
    torch::Tensor rng_state;
    ck.archive.read("torch_rng", rng_state);
    at::Generator gen = at::detail::getDefaultCPUGenerator();
    gen.set_state(rng_state);
    torch::Tensor dropout_state;
    ck.archive.read("dropout_rng", dropout_state);
    m.dropout_generator.set_state(dropout_state);
    m.model->set_generator(m.dropout_generator);
    m.make_replicas();  // from the loaded weights and mode
    for (size_t k = 0; k < m.replica_generators.size(); ++k) {
      torch::Tensor state;
      ck.archive.read("dropout_rng_" + std::to_string(k + 1), state);
      m.replica_generators[k].set_state(state);
    }
  } catch (const c10::Error& e) {
    fail(std::string("cannot restore the optimizer: ") + e.what_without_backtrace());
  }
  try {
    const auto& h = ck.header;
    m.normalizer = ck.normalizer;
    const auto& c = h.at("counters");
    m.progress.episodes = c.at("episodes");
    m.progress.env_steps = c.at("env_steps");
    m.progress.updates = c.at("updates");
    m.progress.evals = c.at("evals");
    m.progress.target_episodes = c.at("target_episodes");
    m.progress.best_eval = c.at("best_eval");
    m.progress.last_eval = c.at("last_eval");
    m.next_eval = c.at("next_eval");
    m.next_switch = c.at("next_switch");
    m.progress.switches = c.at("switches");
    m.progress.comparisons = c.at("comparisons");
    m.loss_scale = c.at("loss_scale");
    m.good_steps = c.at("good_steps");
    m.window.set(h.at("window").at("data").get<std::vector<float>>(),
                 h.at("window").at("mask").get<std::vector<float>>());
    m.wall_offset = c.at("wall_s");
    const auto recent = h.at("recent_rewards").get<std::vector<double>>();
    m.recent.assign(recent.begin(), recent.end());
    m.rng.set_state(rng_from_json(h.at("sampling_rng")));
    std::vector<envs::CartPole::State> states;
    for (const auto& e : h.at("envs")) {
      envs::CartPole::State s;
      const auto phys = e.at("physical").get<std::vector<double>>();
      if (phys.size() != 4) fail("env state must have 4 physical values");
      std::copy(phys.begin(), phys.end(), s.physical.begin());
      s.steps = e.at("steps");
      s.episodes = e.at("episodes");
      s.frequency = e.at("frequency");
      s.needs_reset = e.at("needs_reset");
      s.rng = rng_from_json(e.at("rng"));
      states.push_back(s);
    }
    const auto obs = h.at("observations").get<std::vector<double>>();
    m.venv->set_states(states, std::vector<float>(obs.begin(), obs.end()));
    m.ep_return = h.at("episode_returns").get<std::vector<double>>();
    m.ep_length = h.at("episode_lengths").get<std::vector<int64_t>>();
    if (static_cast<int>(m.ep_return.size()) != m.num_envs ||
        static_cast<int>(m.ep_length.size()) != m.num_envs)
      fail("episode accumulators do not match the number of envs");
  } catch (const nlohmann::json::exception& e) {
    fail(std::string("invalid training state: ") + e.what());
  } catch (const std::invalid_argument& e) {
    fail(std::string("invalid training state: ") + e.what());
  }
  return t;
}

EvaluationResult evaluate_checkpoint(const std::string& checkpoint_path, const EvaluationRequest& request) {
  LoadedCheckpoint ck = load_checkpoint(checkpoint_path);
  const envs::EnvSettings env = evaluation_env(ck.env, request, ck.model->spec().observation_size);
  at::set_num_threads(1);
  const torch::Device device(torch::kCPU);
  const auto rewards =
      play_episodes(*ck.model, ck.env.normalize ? &ck.normalizer : nullptr, env, request.episodes,
                    request.seed, request.sample, request.seed ^ kSamplingStream, device);
  return {env.name, rewards};
}

}  // namespace exac::rl
