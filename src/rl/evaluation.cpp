#include "src/rl/evaluation.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

#include "src/io/config.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/play.hpp"

namespace exac::rl {

envs::EnvSettings evaluation_env(const envs::EnvSettings& own, const EvaluationRequest& request,
                                 int64_t observation_size, int64_t num_actions) {
  if (request.episodes <= 0)
    throw io::UsageError("--episodes must be > 0, got " + std::to_string(request.episodes));
  // Every episode's reward is kept (8 bytes), with --values every step's value and reward too.
  const int64_t most = request.values ? kMaxValueEpisodes : kMaxEvaluationEpisodes;
  if (request.episodes > most)
    throw io::UsageError("--episodes must be at most " + std::to_string(most) +
                         (request.values ? " with --values (it keeps every step of every episode)" : "") +
                         ", got " + std::to_string(request.episodes));
  if (request.seed > kMaxEpisodeSeed - static_cast<uint64_t>(request.episodes))
    throw io::UsageError("--seed + --episodes must stay within " + std::to_string(kMaxEpisodeSeed));
  envs::EnvSettings env = own;
  if (!request.env_name.empty() || !request.env_overrides.empty()) {
    // Options apply on top of the model's own environment, or of the
    // defaults of the environment named by --env.
    std::map<std::string, std::string> overrides;
    if (request.env_name.empty())
      overrides = own.options;
    for (const auto& [key, value] : request.env_overrides) overrides[key] = value;
    try {
      env = envs::resolve_env(request.env_name.empty() ? own.name : request.env_name, overrides);
    } catch (const std::invalid_argument& e) {
      throw io::UsageError(e.what());
    }
  }
  const std::string& family = envs::spec_of(env).family;
  if (family != envs::spec_of(own).family)
    throw io::UsageError("the model was trained on " + own.name + "; " + env.name + " has other dynamics (" +
                         family + ", not " + envs::spec_of(own).family + ")");
  const int f = envs::observation_size(env);
  const int a = envs::num_actions(env);
  if (a != num_actions)
    throw io::UsageError("environment " + env.name + " has " + std::to_string(a) + " actions, the model has " +
                         std::to_string(num_actions));
  if (f != observation_size)
    throw io::UsageError("environment " + env.name + " gives " + std::to_string(f) +
                         " observations, the model expects " + std::to_string(observation_size));
  return env;
}

std::function<void(const StepView&)> progress_observer(const EvaluationRequest& request) {
  if (!request.progress) return {};
  // Per chunk (chunks may be played on several threads, one observer call
  // at a time) the steps it has played and what it last added to the
  // totals: each call changes the totals by its own chunk's delta instead of
  // summing over every chunk so far (10 M episodes are 39 k chunks). A
  // running episode counts steps / max_episode_steps of an episode done (an
  // upper bound on its length, so the estimate errs on the slow side); work
  // is counted in steps, integers, so that the deltas add up exactly.
  struct Chunk {
    int64_t steps = 0, finished = 0, work = 0;
  };
  struct Tally {
    std::map<int64_t, Chunk> chunks;  // by first episode
    int64_t finished = 0, work = 0;
  };
  auto tally = std::make_shared<Tally>();
  return [&request, tally](const StepView& v) {
    Chunk& c = tally->chunks[v.first_episode];
    ++c.steps;
    const int64_t limit = std::max<int64_t>(1, v.max_episode_steps);
    const auto finished = static_cast<int64_t>(std::count(v.done.begin(), v.done.end(), uint8_t{1}));
    const int64_t running = static_cast<int64_t>(v.done.size()) - finished;
    const int64_t work = finished * limit + running * std::min(limit, c.steps);
    tally->finished += finished - c.finished;
    tally->work += work - c.work;
    c.finished = finished;
    c.work = work;
    request.progress(tally->finished, request.episodes,
                     static_cast<double>(tally->work) / static_cast<double>(limit * request.episodes));
  };
}

PlayOptions evaluation_play(const EvaluationRequest& request) {
  PlayOptions play(request.episodes, request.seed);
  if (request.sample) play.sampled(request.seed ^ kSamplingStream);
  return play.observe(progress_observer(request)).parallel(kEvaluationThreads);
}

double critic_value_scale(const nlohmann::json& header) {
  if (!header.contains("reward_scaling")) return 1.0;
  const auto stats = normalizer_from_json(header.at("reward_scaling").at("return_stats"));
  return std::sqrt(stats.var().at(0) + 1e-8);
}

EvaluationResult evaluate_checkpoint(const std::string& checkpoint_path, const EvaluationRequest& request) {
  LoadedCheckpoint ck = load_checkpoint(checkpoint_path);
  return evaluate_checkpoint(ck, request);
}

EvaluationResult evaluate_checkpoint(LoadedCheckpoint& ck, const EvaluationRequest& request) {
  const envs::EnvSettings env = evaluation_env(ck.env, request, ck.model->spec().observation_size,
                                                ck.model->spec().num_actions);
  at::set_num_threads(1);
  const torch::Device device(torch::kCPU);
  std::vector<ValueTrace> traces;
  EvaluationResult result;
  result.env_name = env.name;
  result.rewards = play_episodes(*ck.model, ck.env.normalize ? &ck.normalizer : nullptr, env,
                                 evaluation_play(request).on(device).trace(request.values ? &traces : nullptr));
  if (request.progress) request.progress(request.episodes, request.episodes, 1.0);
  if (request.values) {
    result.gamma = ck.config.train.gamma;
    result.value_scale = critic_value_scale(ck.header);
    result.value = value_fit(traces, result.gamma, result.value_scale);
    result.monte_carlo = monte_carlo_fit(traces, result.gamma, result.value_scale);
  }
  return result;
}

}  // namespace exac::rl
