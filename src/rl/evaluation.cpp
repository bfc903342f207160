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
  // Finished episodes per chunk (chunks may be played on several threads).
  auto finished = std::make_shared<std::map<int64_t, int64_t>>();
  return [&request, finished](const StepView& v) {
    (*finished)[v.first_episode] = std::count(v.done.begin(), v.done.end(), uint8_t{1});
    int64_t total = 0;
    for (const auto& [first, n] : *finished) total += n;
    request.progress(total, request.episodes);
  };
}

double critic_value_scale(const nlohmann::json& header) {
  if (!header.contains("reward_scaling")) return 1.0;
  const auto stats = normalizer_from_json(header.at("reward_scaling").at("return_stats"));
  return std::sqrt(stats.var().at(0) + 1e-8);
}

EvaluationResult evaluate_checkpoint(const std::string& checkpoint_path, const EvaluationRequest& request) {
  LoadedCheckpoint ck = load_checkpoint(checkpoint_path);
  const envs::EnvSettings env = evaluation_env(ck.env, request, ck.model->spec().observation_size,
                                                ck.model->spec().num_actions);
  at::set_num_threads(1);
  const torch::Device device(torch::kCPU);
  std::vector<ValueTrace> traces;
  EvaluationResult result;
  result.env_name = env.name;
  result.rewards = play_episodes(*ck.model, ck.env.normalize ? &ck.normalizer : nullptr, env, request.episodes,
                                 request.seed, request.sample, request.seed ^ kSamplingStream, device,
                                 progress_observer(request), kEvaluationThreads, request.values ? &traces : nullptr);
  if (request.progress) request.progress(request.episodes, request.episodes);
  if (request.values) {
    result.gamma = ck.config.train.gamma;
    result.value_scale = critic_value_scale(ck.header);
    result.value = value_fit(traces, result.gamma, result.value_scale);
  }
  return result;
}

}  // namespace exac::rl
