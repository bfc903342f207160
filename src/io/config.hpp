#pragma once
// Run configuration: plain structs with defaults, one field table that the
// TOML loader, the CLI flags, the checkpoint's JSON copy and the resolved
// config.toml all go through, and validate() naming the bad value.
// Precedence: struct defaults < config file < command-line flags.
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "envs/registry.hpp"

namespace exac::io {

// Bad input from the user (flags, config files, option values): exit code 2.
struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

struct EnvConfig {
  std::string name = "ChallengingCartPole-v1";   // see `exac envs`
  std::map<std::string, std::string> overrides;  // env option key -> value text
  envs::EnvSettings resolve() const { return envs::resolve_env(name, overrides); }
};

struct ModelConfig {
  std::string kind = "baseline";    // model family (baseline: MLP actor and critic)
  int64_t hidden = 64;              // hidden units per layer
  int64_t layers = 2;               // hidden layers of the actor and of the critic
  std::string activation = "tanh";  // tanh | relu
  int64_t window = 8;               // recurrent models: observations per window
  double dropout = 0.0;             // recurrent models: dropout on the attention context
  std::string mode = "bi";          // model4: initial path, bi | uni | dual (dual: fixed, both paths)
};

struct TrainConfig {
  std::string algorithm = "a2c";     // episodic (paper: Monte-Carlo, one env) | a2c (GAE, VectorEnv)
  int64_t episodes = 10000;          // stop at the first update after this many finished episodes
  int64_t seed = 0;                  // env i of the VectorEnv is seeded seed + i; LibTorch seed
  int64_t num_envs = 32;             // a2c: parallel environments
  int64_t n_steps = 16;              // a2c: steps per env per update
  double gamma = 0.99;               // discount (eq. 21)
  double gae_lambda = 0.95;          // a2c: GAE lambda (1 = Monte-Carlo n-step)
  double lr = 1e-3;                  // Adam learning rate
  double entropy_coef = 0.0;         // entropy bonus weight
  double value_coef = 0.5;           // critic loss weight (eq. 24)
  double max_grad_norm = 0.5;        // global gradient-norm clip (0 = off)
  bool normalize_advantages = true;  // z-score advantages per update
  int64_t ppo_epochs = 4;            // ppo: passes over each rollout
  int64_t ppo_minibatches = 4;       // ppo: minibatches per pass
  double clip_eps = 0.2;             // ppo: ratio clip (also clips the inactive path's importance weights)
  bool clip_value = false;           // ppo: clip the value update to +-clip_eps of the rollout's value
  bool amp = false;                  // mixed precision: bf16 autocast on CPU, fp16 + loss scaling on CUDA
  int64_t switch_every = 20;         // model4: compare its two modes every this many episodes (0 = never)
  int64_t switch_episodes = 5;       // model4: greedy episodes per mode per comparison (same seeds)
  double switch_threshold = 0.05;    // model4: switch when the other mode earns this fraction more
  int64_t eval_every = 50;           // evaluate greedily every this many episodes (0 = never)
  int64_t eval_episodes = 20;        // episodes per periodic evaluation
  double stop_reward = 500.0;        // stop once a periodic evaluation mean reaches this (0 = off)
  int64_t threads = 1;               // LibTorch intra-op threads
  int64_t update_threads = 1;        // threads that split every minibatch (data parallel, one replica each)
  std::string device = "cpu";        // cpu | cuda
  double checkpoint_every_s = 30;    // write latest.pt at most this often (seconds), and at the end
};

struct Config {
  EnvConfig env;
  ModelConfig model;
  TrainConfig train;
  void validate() const;  // throws UsageError naming the field and the value
};

enum class FieldType { kInt, kDouble, kBool, kString };

struct FieldInfo {
  std::string key;  // "section.name"
  FieldType type;
  std::string help;
  std::string default_text;
};

// Every settable key, the env options included ("env.noise_std"), with the
// struct defaults (env options: blank, their defaults depend on env.name).
std::vector<FieldInfo> config_fields();

// Sets one key from text; throws UsageError for an unknown key or bad value.
void set_field(Config& config, const std::string& key, const std::string& text);
std::string get_field(const Config& config, const std::string& key);

// Reads a TOML file ([env], [model], [train] tables); throws UsageError with
// the path, and line and column for a syntax error.
Config load_config_file(const std::string& path, Config base = {});
// The resolved config as TOML, every key written (env options resolved), commented.
std::string to_toml(const Config& config);
std::string to_json(const Config& config);
Config from_json(const std::string& json_text);

}  // namespace exac::io
