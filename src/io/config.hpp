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
#include "models/model_spec.hpp"

namespace exac::io {

// Bad input from the user (flags, config files, option values): exit code 2.
struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// The fields, with their defaults. What each one means (and its range) is
// said once, in the field table of config.cpp: `exac train --help` prints it
// and every resolved config.toml carries it as comments.
struct EnvConfig {
  std::string name = envs::kDefaultEnv;
  std::map<std::string, std::string> overrides;
  envs::EnvSettings resolve() const { return envs::resolve_env(name, overrides); }
};

// "fused" where this exac was built with oneDNN, else "reference".
std::string default_gru_backend();
// A backend's name for one of its former names (onednn: fused, torch:
// reference), any other string as it is.
std::string canonical_gru_backend(const std::string& name);
// EXAC_GRU_BACKEND from the environment ("" when unset), as canonical_gru_backend
// names it: it replaces model.gru_backend in every model exac builds, also
// from checkpoints. Throws UsageError naming a value other than fused,
// reference, onednn or torch.
std::string gru_backend_override();

// The shortest text that reads back as v, with a '.' or an exponent so that
// TOML reads it as a float ("1.0", "0.1", "1e-05").
std::string double_text(double v);

struct ModelConfig {
  std::string kind = "baseline";
  int64_t hidden = 64;
  int64_t layers = 2;
  std::string activation = "tanh";
  int64_t window = 8;
  double dropout = 0.0;
  std::string mode = "bi";
  std::string gru_backend = default_gru_backend();
  std::string memory = "window";
  bool critic_trains_memory = false;  // model.memory = carried: the critic's gradient reaches the GRU
  double log_std_init = 0.0;  // continuous actions
};

// Limits of train.seed and train.num_envs (Config::validate).
inline constexpr int64_t kMaxTrainingSeed = 2147483647;
inline constexpr int64_t kMaxNumEnvs = 4096;

struct TrainConfig {
  std::string algorithm = "a2c";
  int64_t episodes = 10000;
  int64_t max_env_steps = 0;
  int64_t seed = 0;
  int64_t num_envs = 32;
  int64_t n_steps = 16;
  double gamma = 0.99;
  double gae_lambda = 0.95;
  double lr = 1e-3;
  bool lr_anneal = false;  // lr decays linearly to 0 over the budget (max_env_steps, else episodes)
  double entropy_coef = 0.0;
  double value_coef = 0.5;
  double max_grad_norm = 0.5;
  bool normalize_advantages = true;
  bool normalize_rewards = false;
  int64_t ppo_epochs = 4;
  int64_t ppo_minibatches = 4;
  double clip_eps = 0.2;
  bool clip_value = false;
  int64_t bptt = 16;  // model.memory = carried: truncated BPTT length, in [1, n_steps]
  bool amp = false;
  int64_t switch_every = 20;
  int64_t switch_episodes = 5;
  double switch_threshold = 0.05;
  int64_t eval_every = 50;
  int64_t eval_episodes = 20;
  double stop_reward = 500.0;
  int64_t threads = 1;
  int64_t update_threads = 1;
  std::string device = "cpu";
  double checkpoint_every_s = 30;
  int64_t snapshot_every_steps = 0;  // also keep snapshots/steps-N.pt at each multiple of env steps (0 = off)
  bool tensorboard = false;  // events.out.tfevents.* in the run directory (docs/tensorboard.md)
};

// Typed views of the text fields, for code that branches on them. The text
// is what the field table, TOML and checkpoints hold; validate() checks it
// through these, so after validate() they cannot throw.
enum class Algorithm { kEpisodic, kA2c, kPpo };
enum class Device { kCpu, kCuda };
Algorithm algorithm_of(const TrainConfig& train);  // throws UsageError naming the value
// model.kind and model.mode as the typed model description has them
// (models/model_spec.hpp); throw UsageError naming the value.
models::ModelKind model_kind_of(const ModelConfig& model);
models::PathMode path_mode_of(const ModelConfig& model);
models::Memory memory_of(const ModelConfig& model);
Device device_of(const TrainConfig& train);        // throws UsageError naming the value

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

// Why `key` has no effect in `config` (for example model.activation on a
// recurrent model), or "" when it is used.
std::string unused_reason(const Config& config, const std::string& key);

// Reads a TOML file ([env], [model], [train] tables); throws UsageError with
// the path, and line and column for a syntax error.
Config load_config_file(const std::string& path, Config base = {});
// The same from TOML text; path only names it in messages.
Config parse_config_text(const std::string& text, const std::string& path, Config base = {});
// The resolved config as TOML, every key written (env options resolved), commented.
std::string to_toml(const Config& config);
std::string to_json(const Config& config);
Config from_json(const std::string& json_text);

}  // namespace exac::io
