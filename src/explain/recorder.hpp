#pragma once
// Recording a checkpoint's greedy play for explanation: per step the raw
// and normalised state, action, probabilities, value, the actor's and the
// critic's attention, the hidden state of each path that ran, and saliency
// (eq. 25) by gradients and by integrated gradients. No LibTorch here.
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "envs/env.hpp"
#include "models/model_spec.hpp"
#include "src/explain/checks.hpp"
#include "src/rl/seeds.hpp"

namespace exac::explain {

struct Recording;

// What to record; the saliency methods and threads (SaliencyOptions) are
// what src/explain/sanity.hpp reads of it.
struct RecordOptions : SaliencyOptions {
  int64_t episodes = 10;
  uint64_t seed = rl::kExplainSeed;  // episode i is seeded seed + i (unseen in training and evaluation)
  // Sanity checks of the saliency maps (model randomisation, deletion) on
  // check_samples evenly spaced steps; they need both saliency methods.
  bool checks = false;
  int64_t check_samples = 256;
  // Carried memory (docs/memory.md): the explanation's window, the last
  // `horizon` observations, through which saliency reaches the action via
  // the carried state; 0: kDefaultHorizon. A window model's explanation
  // covers its own window, and giving a horizon for one is a usage error.
  int64_t horizon = 0;
  static constexpr int64_t kDefaultHorizon = 32;
  // Continuous actions (docs/continuous.md): the action value whose mean the
  // policy's saliency and the deletion check explain (-1: the first; giving
  // one for discrete actions is a usage error).
  int64_t action_value = -1;
  // Progress of each stage (often: throttle it), from the calling thread:
  // "recording episodes" (episodes finished, of o.episodes), "saliency"
  // (recorded steps whose maps are done, of all) and "sanity checks" (parts
  // done, of 2: model randomisation, deletion); `work`, the share done, as
  // rl::EvaluationRequest::progress estimates it (-1: done / total).
  std::function<void(const std::string& stage, int64_t done, int64_t total, double work)> progress;
  // Called once, when the episodes are played and sorted and before the
  // saliency: the recording without its saliency and checks (exac explain
  // starts its t-SNE of the states here, to run beside the saliency).
  std::function<void(const Recording& played)> played;
};

// Row-major arrays; N = steps recorded, T = window, F = variables, A = actions.
struct Recording {
  std::string checkpoint, env_name;
  models::ModelKind model_kind = models::ModelKind::kBaseline;
  models::PathMode mode = models::PathMode::kNone;
  std::vector<std::string> variables;  // F observation names
  std::vector<std::string> action_names;  // A, the environment's
  int64_t steps = 0, window = 1, features = 0, actions = 0;
  std::vector<double> episode_rewards;
  std::vector<int64_t> episode, step;  // [N]
  std::vector<float> raw, normalized;  // [N, F]: as the env emitted it, as the model saw it
  // The environment's ground truth at each step (G variables: the physical
  // state, observed or not, then the parameters in force): [N, G].
  std::vector<envs::GroundTruthVariable> truth_variables;
  std::vector<double> truth;
  std::vector<float> windows, masks;  // [N, T, F], [N, T]: the model's input (carried: the horizon)
  // Carried memory: the state after each step [N, S], and the state before
  // each row's horizon window (zeros where it holds the episode's start)
  // [N, S]; T is then the horizon. Empty for a window model.
  int64_t state_size = 0;
  std::vector<float> state, initial;
  std::vector<int> action;   // [N] greedy (discrete actions; empty for continuous ones)
  std::vector<float> probs;  // [N, A] (discrete actions; empty for continuous ones)
  // Continuous actions (docs/continuous.md): A values per step, applied (the
  // mean clipped to [action_low, action_high]) and the policy's mean, [N, A];
  // value_index: the value whose mean the "policy" saliency differentiates.
  bool continuous = false;
  std::vector<float> action_values, mean;
  std::vector<double> action_low, action_high;
  int64_t value_index = 0;
  std::vector<float> value;            // [N], in reward units (the critic's output x value_scale)
  double value_scale = 1.0;            // rl::critic_value_scale: 1 unless trained with reward scaling
  // Attention (empty for the baseline): temporal [N, T] over window positions
  // (0 oldest, T-1 newest), feature [N, F].
  std::vector<float> actor_temporal, actor_feature, critic_temporal, critic_feature;
  // Per path that ran: the encoder state at the newest window step, as the heads read it: [N, H].
  std::map<std::string, std::vector<float>> hidden;
  std::map<std::string, int64_t> hidden_size;
  // Saliency over the window [N, T, F] with respect to the normalised input,
  // for the chosen action's log-probability, or (continuous) the mean of
  // action value value_index ("policy"), and the value ("value").
  // grad_*: |d target / d input|. ig_*: integrated gradients (signed; they sum
  // to target(input) - target(zero window)). Empty when not computed. The
  // value's maps are in reward units too.
  std::vector<float> grad_policy, grad_value, ig_policy, ig_value;
  SanityChecks checks;  // empty unless RecordOptions::checks
};

// Throws io::UsageError naming the bad option.
void validate(const RecordOptions& options);

// What the policy's saliency differentiates, in words: "the chosen action's
// log-probability", or "the policy's mean torque" for a continuous action.
std::string policy_target(const Recording& r);

// Throws std::runtime_error for a bad checkpoint, io::UsageError for bad options.
Recording record(const std::string& checkpoint, const RecordOptions& options);

// Per-variable importance: |saliency| summed over window steps, averaged over
// steps, normalised to sum to 1. saliency: [N, T, F].
std::vector<double> importance(const std::vector<float>& saliency, int64_t steps, int64_t window,
                               int64_t features);

// How far back the decisions look: the share of |saliency| at each lag
// (0: the newest observation, T - 1: the oldest of the window or horizon),
// summed over variables and steps, and the lags by which half and 90% of
// it is reached. saliency: [N, T, F].
struct LagProfile {
  std::vector<double> mass;  // [T], sums to 1 (all 0 when the saliency is)
  int64_t median = 0, p90 = 0;
};
LagProfile lag_profile(const std::vector<float>& saliency, int64_t steps, int64_t window, int64_t features);

}  // namespace exac::explain
