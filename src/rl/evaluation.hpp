#pragma once
// Evaluating a saved checkpoint on unseen episodes. No LibTorch in this
// header, so that the command-line tools compile quickly.
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "envs/registry.hpp"
#include "src/rl/returns.hpp"
#include "src/rl/seeds.hpp"

namespace exac::rl {

struct EvaluationRequest {
  std::string env_name;  // empty: the checkpoint's own environment
  std::map<std::string, std::string> env_overrides;
  int64_t episodes = 100;
  uint64_t seed = kEvaluateSeed;  // episode i is seeded seed + i
  bool sample = false;            // sample actions instead of the greedy argmax
  bool values = false;            // also fit the critic's values to the returns (checkpoints only)
  // Called at every step (often: throttle it): episodes finished so far, of
  // episodes, and the estimated share of the work done. Episodes run in
  // batches that end together, so the share counts a running episode's
  // steps against its time limit (progress_observer).
  std::function<void(int64_t finished, int64_t episodes, double done)> progress;
};

// The most episodes one evaluation plays: 80 MB of rewards; with --values,
// whose traces keep two floats per step, up to 0.4 GB at 500 steps.
inline constexpr int64_t kMaxEvaluationEpisodes = 10'000'000;
inline constexpr int64_t kMaxValueEpisodes = 100'000;

// Threads that play greedy evaluations (chunks of 256 episodes each; the
// results do not depend on it). Sampled evaluations run on one.
inline constexpr int64_t kEvaluationThreads = 2;

// The step observer that turns play_episodes' steps into progress calls.
struct StepView;
std::function<void(const StepView&)> progress_observer(const EvaluationRequest& request);
// How an evaluation plays (episodes, seeds, greedy or sampled, threads,
// progress): one place for a checkpoint's and an export's evaluation.
struct PlayOptions;
PlayOptions evaluation_play(const EvaluationRequest& request);

struct EvaluationResult {
  std::string env_name;
  std::vector<double> rewards;
  // With request.values: the critic against the discounted returns of the
  // played episodes, in reward units (gamma of the checkpoint's config;
  // value_scale undoes train.normalize_rewards' scaling, 1 without it).
  std::optional<ValueFit> value;
  // With request.values: the critic against Monte-Carlo returns alone (no
  // bootstrap), with the constant predictor as the reference.
  std::optional<MonteCarloFit> monte_carlo;
  double gamma = 0.0, value_scale = 1.0;
};

// What the critic's output is multiplied by to be in reward units, from a
// checkpoint's header: a run with train.normalize_rewards learnt returns of
// rewards scaled by 1 / sqrt(var(G) + 1e-8) (src/rl/rollout.hpp), so
// sqrt(var(G) + 1e-8) of its return statistics; 1 without reward scaling.
double critic_value_scale(const nlohmann::json& header);

// Throws std::runtime_error for a bad checkpoint, io::UsageError for a bad request.
EvaluationResult evaluate_checkpoint(const std::string& checkpoint_path, const EvaluationRequest& request);
// The same with a checkpoint already loaded (its model in the mode it is set to).
struct LoadedCheckpoint;
EvaluationResult evaluate_checkpoint(LoadedCheckpoint& checkpoint, const EvaluationRequest& request);

// The environment a request plays: its options on top of `own` (or of the
// defaults of request.env_name). Throws io::UsageError for a bad request
// (episodes <= 0, unknown environment or option), an environment of another
// family than `own` (other dynamics: the model's inputs would mean something
// else) or one whose observations or actions do not fit the model.
envs::EnvSettings evaluation_env(const envs::EnvSettings& own, const EvaluationRequest& request,
                                 int64_t observation_size, int64_t num_actions);

}  // namespace exac::rl
