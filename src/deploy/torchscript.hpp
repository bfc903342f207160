#pragma once
// Internal: a trained model as a self-contained TorchScript module, and
// reading one back. Includes LibTorch.
#include <torch/script.h>

#include <string>
#include <vector>

#include "envs/registry.hpp"
#include "envs/vector_env.hpp"
#include "models/actor_critic.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/play.hpp"

namespace exac::deploy {

// --mode for `model`: empty, the model's own mode; else one of its modes.
// Throws std::invalid_argument naming the value.
models::PathMode resolve_mode(const models::ActorCriticImpl& model, const std::string& mode);

// Builds the module for `model` in `mode` (resolve_mode's). The
// normaliser (null: none) is baked in, so the module takes raw observations.
// Methods: forward(window, mask) -> (logits, value), act, attention, saliency;
// with carried memory forward(obs, state) -> (logits, value, next_state),
// act(obs, state) -> (action, next_state) and initial_state(batch).
// Continuous actions: logits is the Gaussian's mean, act the mean clipped
// to the bounds (buffers action_low, action_high), and distribution(...)
// gives the mean and the log standard deviations (parameter log_std).
// value_scale (attribute `value_scale`) turns forward's value, in the scale
// the critic was trained in, into reward units (rl::critic_value_scale).
// Throws std::invalid_argument for a mode the model does not have.
torch::jit::Module build_module(models::ActorCriticImpl& model, const envs::RunningNormalizer* normalizer,
                                const envs::EnvSettings& env, models::PathMode mode, double value_scale = 1.0);

// An export read back, with its metadata checked.
struct LoadedExport {
  torch::jit::Module module;
  std::string model_kind, mode, exac_version;
  int64_t window_length = 1, observation_size = 0, num_actions = 0;
  int64_t state_size = 0;  // carried memory's state per stream (0: window memory)
  // Continuous actions: the bounds of each value and the policy's log standard deviations [A].
  bool continuous = false;
  std::vector<double> action_low, action_high;
  torch::Tensor log_std;
  std::vector<std::string> observation_names;
  envs::EnvSettings env;  // the environment the model was trained on
  // Reward units per unit of forward's value; an export made before the
  // attribute existed has none (has_value_scale false, value_scale 1).
  double value_scale = 1.0;
  bool has_value_scale = false;
};

// Throws std::runtime_error with one line naming the path: missing, not
// TorchScript, or TorchScript that is not an exac export.
LoadedExport load_export(const std::string& path);
// The environment's name an export records, without resolving it (the
// environment may be a user's, registered afterwards). Throws as load_export.
std::string load_export_env_name(const std::string& path);

// An export as a policy on raw windows: forward(window, mask), or with
// carried memory forward(newest observation, state) and the next state.
// Keeps a reference to e.
rl::PolicyFn export_policy(LoadedExport& e);
// A checkpoint's native model behind its normaliser (frozen; padding stays
// zero, as in training), as a policy on raw windows. Keeps a reference to ck.
rl::PolicyFn checkpoint_policy(rl::LoadedCheckpoint& ck);

}  // namespace exac::deploy
