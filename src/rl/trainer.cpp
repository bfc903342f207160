#include "src/rl/trainer.hpp"

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <deque>
#include <numeric>
#include <sstream>

#include "envs/vector_env.hpp"
#include "models/actor_critic.hpp"
#include "src/io/files.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/evaluate.hpp"
#include "src/rl/returns.hpp"
#include "src/version.hpp"

namespace exac::rl {
namespace {

using Clock = std::chrono::steady_clock;
constexpr uint64_t kSamplingStream = 0x5eed5a3b1e000000ULL;  // action sampling rng: seed ^ this
// Periodic evaluation: episode i is seeded base + seed * 1000 + i, apart from
// training seeds (seed + env) and from `exac evaluate`'s default (1000000 + i),
// so that choosing best.pt does not bias a later evaluation.
constexpr uint64_t kEvalSeedBase = 500000;
constexpr size_t kRecentWindow = 20;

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

}  // namespace

struct Trainer::Impl {
  io::Config cfg;
  envs::EnvSettings env;
  torch::Device device{torch::kCPU};
  std::shared_ptr<models::ActorCriticImpl> model;
  std::unique_ptr<torch::optim::Adam> optimizer;
  std::unique_ptr<envs::VectorEnv> venv;
  envs::RunningNormalizer normalizer;
  envs::Rng rng;
  std::vector<double> ep_return;
  std::vector<int64_t> ep_length;
  std::deque<double> recent;
  Progress progress;
  int64_t next_eval = 0;
  double wall_offset = 0.0;
  Clock::time_point started = Clock::now();
  std::vector<TrainerSink*> sinks;
  int obs_size = 4;
  int num_envs = 1;

  // Rollout storage, time-major [T, N].
  std::vector<float> obs, values, next_values, rewards, advantages, returns;
  std::vector<int64_t> actions;
  std::vector<uint8_t> terminated, ended;

  double wall() const { return wall_offset + std::chrono::duration<double>(Clock::now() - started).count(); }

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
    optimizer =
        std::make_unique<torch::optim::Adam>(model->parameters(), torch::optim::AdamOptions(cfg.train.lr));
    num_envs = cfg.train.algorithm == "episodic" ? 1 : static_cast<int>(cfg.train.num_envs);
    venv = std::make_unique<envs::VectorEnv>(env, num_envs, static_cast<uint64_t>(cfg.train.seed));
    obs_size = venv->observation_size();
    normalizer = envs::RunningNormalizer(obs_size);
    rng = envs::Rng(static_cast<uint64_t>(cfg.train.seed) ^ kSamplingStream);
    ep_return.assign(num_envs, 0.0);
    ep_length.assign(num_envs, 0);
    progress.target_episodes = cfg.train.episodes;
    next_eval = cfg.train.eval_every;
  }

  void fresh_start() { venv->reset(); }

  void prepare(const float* raw, float* out, int rows, bool update_stats) {
    if (env.normalize) {
      if (update_stats) normalizer.update(raw, rows);
      normalizer.normalize(raw, out, rows);
    } else {
      std::copy(raw, raw + rows * obs_size, out);
    }
  }

  models::PolicyOutput forward(float* data, int64_t rows) {
    const torch::Tensor x = torch::from_blob(data, {rows, 1, obs_size}).to(device);
    const torch::Tensor mask = torch::ones({rows, 1}, torch::TensorOptions().device(device));
    return model->forward(x, mask);
  }

  void finish_episode(int i) {
    ++progress.episodes;
    EpisodeRecord rec{progress.episodes, progress.env_steps, ep_return[i], ep_length[i], wall()};
    recent.push_back(ep_return[i]);
    if (recent.size() > kRecentWindow) recent.pop_front();
    ep_return[i] = 0.0;
    ep_length[i] = 0;
    for (auto* s : sinks) s->on_episode(rec);
  }

  // Collects up to max_steps steps of every env (episodic: until env 0's
  // episode ends). Returns the number of steps T.
  int64_t collect(int64_t max_steps, bool until_episode_end) {
    torch::NoGradGuard no_grad;
    const int n = num_envs;
    const int f = obs_size;
    obs.resize(static_cast<size_t>(max_steps) * n * f);
    values.resize(max_steps * n);
    next_values.resize(max_steps * n);
    rewards.resize(max_steps * n);
    actions.resize(max_steps * n);
    terminated.resize(max_steps * n);
    ended.resize(max_steps * n);
    std::vector<int> act(n);
    std::vector<float> final_obs(static_cast<size_t>(n) * f);
    std::vector<int> truncated_envs;
    int64_t t = 0;
    for (; t < max_steps; ++t) {
      float* slot = obs.data() + t * n * f;
      prepare(venv->observations(), slot, n, /*update_stats=*/true);
      const auto out = forward(slot, n);
      const torch::Tensor probs = torch::softmax(out.logits, -1).to(torch::kCPU).contiguous();
      const torch::Tensor v = out.value.to(torch::kCPU).contiguous();
      std::copy(v.data_ptr<float>(), v.data_ptr<float>() + n, values.begin() + t * n);
      sample_actions(probs.data_ptr<float>(), n, envs::kNumActions, rng, act.data());
      venv->step(act.data());
      progress.env_steps += n;
      truncated_envs.clear();
      bool episode0_ended = false;
      for (int i = 0; i < n; ++i) {
        const int64_t k = t * n + i;
        actions[k] = act[i];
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
        std::vector<float> raw(static_cast<size_t>(m) * f);
        for (int j = 0; j < m; ++j)
          std::copy(venv->final_observation(truncated_envs[j]),
                    venv->final_observation(truncated_envs[j]) + f, raw.begin() + j * f);
        prepare(raw.data(), final_obs.data(), m, /*update_stats=*/false);
        const torch::Tensor fv = forward(final_obs.data(), m).value.to(torch::kCPU).contiguous();
        for (int j = 0; j < m; ++j) next_values[t * n + truncated_envs[j]] = fv.data_ptr<float>()[j];
      }
      if (until_episode_end && episode0_ended) {
        ++t;
        break;
      }
    }
    const int64_t steps = t;
    // V(s_{t+1}) for steps that did not end an episode.
    for (int64_t s = 0; s + 1 < steps; ++s)
      for (int i = 0; i < n; ++i)
        if (!ended[s * n + i]) next_values[s * n + i] = values[(s + 1) * n + i];
    std::vector<float> last(static_cast<size_t>(n) * f);
    prepare(venv->observations(), last.data(), n, /*update_stats=*/false);
    const torch::Tensor lv = forward(last.data(), n).value.to(torch::kCPU).contiguous();
    for (int i = 0; i < n; ++i)
      if (!ended[(steps - 1) * n + i]) next_values[(steps - 1) * n + i] = lv.data_ptr<float>()[i];
    return steps;
  }

  UpdateRecord update(int64_t steps) {
    const int n = num_envs;
    const int64_t rows = steps * n;
    const double lambda = cfg.train.algorithm == "episodic" ? 1.0 : cfg.train.gae_lambda;
    advantages.resize(rows);
    returns.resize(rows);
    gae(steps, n, cfg.train.gamma, lambda, rewards.data(), values.data(), next_values.data(),
        terminated.data(), ended.data(), advantages.data(), returns.data());
    // Explained variance of the rollout's value estimates.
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

    const auto out = forward(obs.data(), rows);
    const torch::Tensor act = torch::from_blob(actions.data(), {rows, 1}, torch::kInt64).to(device);
    const torch::Tensor adv = torch::from_blob(advantages.data(), {rows}).to(device);
    const torch::Tensor ret = torch::from_blob(returns.data(), {rows}).to(device);
    const torch::Tensor logp = torch::log_softmax(out.logits, -1);
    const torch::Tensor logp_a = logp.gather(1, act).squeeze(1);
    const torch::Tensor entropy = -(logp.exp() * logp).sum(-1).mean();
    const torch::Tensor policy_loss = -(logp_a * adv).mean();          // eq. 23
    const torch::Tensor value_loss = (ret - out.value).pow(2).mean();  // eq. 24
    const torch::Tensor loss =
        policy_loss + cfg.train.value_coef * value_loss - cfg.train.entropy_coef * entropy;
    optimizer->zero_grad();
    loss.backward();
    const double max_norm =
        cfg.train.max_grad_norm > 0 ? cfg.train.max_grad_norm : std::numeric_limits<double>::infinity();
    const double grad_norm = torch::nn::utils::clip_grad_norm_(model->parameters(), max_norm);
    optimizer->step();
    ++progress.updates;
    return {progress.updates,
            progress.env_steps,
            policy_loss.item<double>(),
            value_loss.item<double>(),
            entropy.item<double>(),
            grad_norm,
            explained};
  }

  void evaluate_now() {
    const auto rewards_eval =
        play_episodes(*model, env.normalize ? &normalizer : nullptr, env, cfg.train.eval_episodes,
                      kEvalSeedBase + static_cast<uint64_t>(cfg.train.seed) * 1000, false, 0, device);
    const double mean = std::accumulate(rewards_eval.begin(), rewards_eval.end(), 0.0) / rewards_eval.size();
    double var = 0;
    for (double r : rewards_eval) var += (r - mean) * (r - mean);
    EvalRecord rec{progress.episodes, progress.env_steps, mean, std::sqrt(var / rewards_eval.size()),
                   mean > progress.best_eval};
    ++progress.evals;
    progress.last_eval = mean;
    if (rec.improved) progress.best_eval = mean;
    return emit_eval(rec);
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
  h["model"] = {{"kind", m.cfg.model.kind}, {"parameters", describe_parameters(*m.model)}};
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
                   {"next_eval", m.next_eval}};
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
  if (request.episodes <= 0)
    throw io::UsageError("--episodes must be > 0, got " + std::to_string(request.episodes));
  LoadedCheckpoint ck = load_checkpoint(checkpoint_path);
  envs::EnvSettings env = ck.env;
  if (!request.env_name.empty() || !request.env_overrides.empty()) {
    // Options apply on top of the checkpoint's own environment, or of the
    // defaults of the environment named by --env.
    std::map<std::string, std::string> overrides;
    if (request.env_name.empty())
      for (const auto& o : envs::option_specs()) overrides[o.key] = envs::option_value(ck.env, o.key);
    for (const auto& [key, value] : request.env_overrides) overrides[key] = value;
    try {
      env = envs::resolve_env(request.env_name.empty() ? ck.env.name : request.env_name, overrides);
    } catch (const std::invalid_argument& e) {
      throw io::UsageError(e.what());
    }
  }
  const int f = env.options.mask_velocity ? 2 : 4;
  if (f != ck.model->spec().observation_size)
    throw io::UsageError("environment " + env.name + " gives " + std::to_string(f) +
                         " observations, the checkpoint's model expects " +
                         std::to_string(ck.model->spec().observation_size));
  at::set_num_threads(1);
  const torch::Device device(torch::kCPU);
  const auto rewards =
      play_episodes(*ck.model, ck.env.normalize ? &ck.normalizer : nullptr, env, request.episodes,
                    request.seed, request.sample, request.seed ^ kSamplingStream, device);
  return {env.name, rewards};
}

}  // namespace exac::rl
