#pragma once
// Internal: what a checkpoint holds besides its container, and how a model
// is rebuilt from it with its architecture checked. Includes LibTorch.
#include <torch/serialize/input-archive.h>
#include <torch/serialize/output-archive.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "envs/registry.hpp"
#include "envs/vector_env.hpp"
#include "models/actor_critic.hpp"
#include "src/io/config.hpp"

namespace exac::rl {

models::ModelSpec model_spec(const io::Config& config, const envs::EnvSettings& env);

// Names and shapes of every parameter, for the architecture check.
nlohmann::json describe_parameters(const models::ActorCriticImpl& model);
// The policy's action space, as checkpoints record it (header model.action_space):
// {"continuous": false, "n": 2} or {"continuous": true, "n": 1, "low": [-2.0], "high": [2.0]}.
nlohmann::json action_space_to_json(const models::ModelSpec& spec);

nlohmann::json normalizer_to_json(const envs::RunningNormalizer& norm);
envs::RunningNormalizer normalizer_from_json(const nlohmann::json& j);

struct LoadedCheckpoint {
  std::string path;
  nlohmann::json header;
  io::Config config;
  envs::EnvSettings env;
  std::shared_ptr<models::ActorCriticImpl> model;
  envs::RunningNormalizer normalizer;
  torch::serialize::InputArchive archive;  // the whole payload (model, optimizer, ...)
};

// Verifies container, version and architecture, loads the weights. Throws
// std::runtime_error with one line naming the path.
LoadedCheckpoint load_checkpoint(const std::string& path);

}  // namespace exac::rl
