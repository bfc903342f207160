#include "src/rl/trainer.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <numeric>

#include "src/io/files.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/learner.hpp"
#include "src/rl/play.hpp"
#include "src/rl/returns.hpp"
#include "src/rl/rollout.hpp"
#include "src/rl/seeds.hpp"
#include "src/rl/training_state.hpp"
#include "src/stats/stats.hpp"

namespace exac::rl {
namespace {

using Clock = std::chrono::steady_clock;

torch::Device device_of(const io::Config& c) {
  if (io::device_of(c.train) == io::Device::kCuda) {
    if (!torch::cuda::is_available())
      throw io::UsageError(
          "train.device = cuda, but CUDA is not available (this LibTorch build has no CUDA support or no GPU "
          "is visible)");
    return torch::Device(torch::kCUDA);
  }
  return torch::Device(torch::kCPU);
}

// LibTorch's settings before any model exists: threads, then the seed that
// initialises the model's weights.
io::Config prepare_torch(io::Config config) {
  config.validate();
  at::set_num_threads(static_cast<int>(config.train.threads));
  torch::manual_seed(static_cast<uint64_t>(config.train.seed));
  return config;
}

}  // namespace

struct Trainer::Impl {
  explicit Impl(const io::Config& config)
      : cfg(prepare_torch(config)),
        env(cfg.env.resolve()),
        algorithm(io::algorithm_of(cfg.train)),
        learner(cfg, rl::model_spec(cfg, env), device_of(cfg)),
        collector(env, algorithm == io::Algorithm::kEpisodic ? 1 : static_cast<int>(cfg.train.num_envs),
                  static_cast<uint64_t>(cfg.train.seed), static_cast<int>(learner.model().window_length())),
        rng(static_cast<uint64_t>(cfg.train.seed) ^ kSamplingStream) {
    if (cfg.train.normalize_rewards) collector.enable_reward_scaling(cfg.train.gamma);
    if (algorithm == io::Algorithm::kEpisodic && collector.env(0).time_limit() <= 0)
      throw io::UsageError(
          "train.algorithm = episodic collects whole episodes and needs the environment's time "
          "limit; " +
          env.name + " gives none (a Python environment: env.spec.max_episode_steps)");
    counters.progress.target_episodes = cfg.train.episodes;
    counters.evaluation = EverySchedule(cfg.train.eval_every);
    counters.switching = EverySchedule(cfg.train.switch_every);
  }

  io::Config cfg;
  envs::EnvSettings env;
  io::Algorithm algorithm;
  Learner learner;
  RolloutCollector collector;
  Rng rng;  // action sampling and minibatch shuffling
  Rollout rollout;
  TrainerCounters counters;
  Clock::time_point started = Clock::now();
  std::vector<TrainerSink*> sinks;
  Trainer* owner = nullptr;

  double wall() const {
    return counters.wall_offset + std::chrono::duration<double>(Clock::now() - started).count();
  }

  void finish_episode(double reward, int64_t length, int64_t regime) {
    auto& p = counters.progress;
    ++p.episodes;
    const EpisodeRecord rec{p.episodes, collector.env_steps(), reward, length,
                            wall(),     learner.model().mode(), regime};
    counters.recent.push_back(reward);
    if (counters.recent.size() > kRecentEpisodes) counters.recent.pop_front();
    for (auto* s : sinks) s->on_episode(rec);
  }

  // The share of the budget still ahead, in [0, 1]: of train.max_env_steps
  // where set, else of train.episodes.
  double remaining_budget() const {
    const auto& t = cfg.train;
    const double done = t.max_env_steps > 0
                            ? static_cast<double>(collector.env_steps()) / static_cast<double>(t.max_env_steps)
                            : static_cast<double>(counters.progress.episodes) / static_cast<double>(t.episodes);
    return std::clamp(1.0 - done, 0.0, 1.0);
  }

  UpdateRecord iterate() {
    const bool episodic = algorithm == io::Algorithm::kEpisodic;
    const int64_t max_steps = episodic ? collector.env(0).time_limit() : cfg.train.n_steps;
    collector.collect(learner.model(), learner.device(), max_steps, /*until_first_env_ends=*/episodic, rng,
                      rollout, [this](double reward, int64_t length, int64_t regime) { finish_episode(reward, length, regime); });
    const double lambda = episodic ? 1.0 : cfg.train.gae_lambda;  // episodic: eq. 22, R_t - V(s_t)
    const double explained =
        compute_advantages(rollout, cfg.train.gamma, lambda, cfg.train.normalize_advantages);
    const double lr = cfg.train.lr_anneal ? cfg.train.lr * remaining_budget() : cfg.train.lr;
    if (cfg.train.lr_anneal) learner.set_learning_rate(lr);
    UpdateRecord rec = learner.update(rollout, rng);
    rec.learning_rate = lr;
    rec.update = ++counters.progress.updates;
    rec.env_steps = collector.env_steps();
    rec.explained_variance = explained;
    return rec;
  }

  void evaluate_now() {
    auto& p = counters.progress;
    const auto rewards =
        play_episodes(learner.model(), collector.normalizer(), env,
                      PlayOptions(cfg.train.eval_episodes, periodic_eval_seed(static_cast<uint64_t>(cfg.train.seed)))
                          .on(learner.device()));
    const stats::Summary s = stats::summarize(rewards);  // population std, as everywhere
    const EvalRecord rec{p.episodes, collector.env_steps(), s.mean, s.std, p.evals == 0 || s.mean > p.best_eval};
    ++p.evals;
    p.last_eval = s.mean;
    if (rec.improved) p.best_eval = s.mean;
    for (auto* sink : sinks) sink->on_eval(rec, *owner);
  }

  // Model-4: compare both modes on the same seeds, on two threads, each
  // with its own CPU copy of the model and the frozen normaliser.
  void compare_modes() {
    auto& model = learner.model();
    const models::PathMode current = model.mode(), other = learner.inactive_mode();
    std::map<models::PathMode, std::shared_ptr<models::ActorCriticImpl>> copies;
    for (const auto& mode : {current, other}) {
      auto c = models::copy_model(model);
      c->to(torch::kCPU);
      c->set_mode(mode);
      copies[mode] = c;
    }
    const envs::RunningNormalizer* live = collector.normalizer();
    const envs::RunningNormalizer frozen = live ? *live : envs::RunningNormalizer();
    // Under a regime schedule the comparison plays the dynamics env 0 is in
    // now, not those a fresh environment starts with.
    const envs::EnvSettings now = collector.env(0).settings_in_force(env);
    const ModeSwitcher switcher(cfg.train.switch_threshold, cfg.train.switch_episodes,
                                mode_switch_seed(static_cast<uint64_t>(cfg.train.seed)));
    const SwitchRecord rec =
        switcher.compare(counters.progress.episodes, current, other,
                         [&](models::PathMode mode, uint64_t first, int64_t count) {
                           const auto r = play_episodes(*copies.at(mode), live ? &frozen : nullptr, now,
                                                        PlayOptions(count, first));
                           return std::accumulate(r.begin(), r.end(), 0.0) / static_cast<double>(r.size());
                         });
    ++counters.progress.comparisons;
    if (rec.switched) {
      model.set_mode(other);
      ++counters.progress.switches;
    }
    for (auto* s : sinks) s->on_switch(rec);
  }
};

Trainer::Trainer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) { impl_->owner = this; }

Trainer::Trainer(io::Config config) : Trainer(std::make_unique<Impl>(config)) { impl_->collector.reset(); }

Trainer::~Trainer() = default;

std::unique_ptr<Trainer> Trainer::resume(const std::string& checkpoint_path) {
  LoadedCheckpoint ck = load_checkpoint(checkpoint_path);
  std::unique_ptr<Trainer> t(new Trainer(std::make_unique<Impl>(ck.config)));
  auto& m = *t->impl_;
  restore_training_state(ck, m.learner, m.collector, m.counters, m.rng);
  return t;
}

void Trainer::add_sink(TrainerSink* sink) { impl_->sinks.push_back(sink); }

void Trainer::set_target_episodes(int64_t episodes) {
  const int64_t done = impl_->counters.progress.episodes;
  if (episodes <= 0) throw io::UsageError("train.episodes must be > 0, got " + std::to_string(episodes));
  if (episodes < done)
    throw io::UsageError("--episodes " + std::to_string(episodes) + " is below the " + std::to_string(done) +
                         " episodes this run has already done; give at least " + std::to_string(done));
  impl_->counters.progress.target_episodes = episodes;
  impl_->cfg.train.episodes = episodes;
}

const io::Config& Trainer::config() const { return impl_->cfg; }

const models::ModelSpec& Trainer::model_spec() const { return impl_->learner.model().spec(); }

Progress Trainer::progress() const {
  const auto& m = *impl_;
  Progress p = m.counters.progress;
  p.env_steps = m.collector.env_steps();
  p.wall_s = m.wall();
  p.mode = m.learner.model().mode();
  const auto& recent = m.counters.recent;
  p.recent_mean = recent.empty() ? 0.0 : std::accumulate(recent.begin(), recent.end(), 0.0) / recent.size();
  return p;
}

Trainer::Outcome Trainer::run(const std::atomic<bool>* stop) {
  auto& m = *impl_;
  auto& p = m.counters.progress;
  m.started = Clock::now();
  const int64_t max_steps = m.cfg.train.max_env_steps;
  while (p.episodes < p.target_episodes && (max_steps == 0 || m.collector.env_steps() < max_steps)) {
    if (stop != nullptr && stop->load()) return Outcome::kInterrupted;
    const UpdateRecord rec = m.iterate();
    for (auto* s : m.sinks) s->on_update(rec);
    if (m.learner.switching() && m.counters.switching.due(p.episodes)) m.compare_modes();
    bool reached = false;
    if (m.counters.evaluation.due(p.episodes)) {
      m.evaluate_now();
      reached = m.cfg.train.stop_reward != 0 && p.last_eval >= m.cfg.train.stop_reward;
    }
    for (auto* s : m.sinks) s->on_iteration(*this);
    if (reached) return Outcome::kReachedStopReward;
  }
  return Outcome::kFinished;
}

uint32_t Trainer::parameters_crc() const {
  uint32_t crc = 0;
  for (const auto& p : impl_->learner.model().parameters()) {
    const torch::Tensor c = p.detach().to(torch::kCPU).contiguous();
    crc = io::crc32(c.data_ptr(), c.numel() * c.element_size(), crc);
  }
  return crc;
}

void Trainer::save_checkpoint(const std::string& path) const {
  const auto& m = *impl_;
  const Progress p = progress();
  save_training_state(path, {m.cfg, m.learner, m.collector, m.counters, p, m.rng});
}

}  // namespace exac::rl
