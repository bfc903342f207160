// Config::validate, the typed values of its names and unused_reason
// (src/io/config.hpp): what a config may hold, each bad value named.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "src/io/config.hpp"

namespace exac::io {
namespace {

void require(bool ok, const std::string& message) {
  if (!ok) throw UsageError(message);
}

}  // namespace

models::ModelKind model_kind_of(const ModelConfig& m) {
  try {
    return models::parse_model_kind(m.kind);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

models::PathMode path_mode_of(const ModelConfig& m) {
  try {
    return models::parse_path_mode(m.mode);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

models::Memory memory_of(const ModelConfig& m) {
  try {
    return models::parse_memory(m.memory);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

Algorithm algorithm_of(const TrainConfig& t) {
  if (t.algorithm == "episodic") return Algorithm::kEpisodic;
  if (t.algorithm == "a2c") return Algorithm::kA2c;
  if (t.algorithm == "ppo") return Algorithm::kPpo;
  throw UsageError("train.algorithm must be episodic, a2c or ppo, got '" + t.algorithm + "'");
}

Device device_of(const TrainConfig& t) {
  if (t.device == "cpu") return Device::kCpu;
  if (t.device == "cuda") return Device::kCuda;
  throw UsageError("train.device must be cpu or cuda, got '" + t.device + "'");
}

std::string default_gru_backend() {
#ifdef EXAC_HAVE_ONEDNN
  return "fused";
#else
  return "reference";
#endif
}

std::string canonical_gru_backend(const std::string& name) {
  if (name == "onednn") return "fused";  // the names before 2026-12-17: configs and checkpoints keep them
  if (name == "torch") return "reference";
  return name;
}

// One check for model.gru_backend and EXAC_GRU_BACKEND: a known backend, built in.
static void check_gru_backend(const std::string& value, const std::string& what) {
  const std::string name = canonical_gru_backend(value);
  if (name != "reference" && name != "fused")
    throw UsageError(what + " must be fused or reference (or their former names onednn and torch), got '" +
                     value + "'");
  if (name == "fused" && default_gru_backend() != "fused")
    throw UsageError(what + " = fused: this exac was built without oneDNN (install libdnnl-dev and rebuild)");
}

std::string gru_backend_override() {
  const char* v = std::getenv("EXAC_GRU_BACKEND");
  if (v == nullptr || *v == 0) return "";
  check_gru_backend(v, "EXAC_GRU_BACKEND");
  return canonical_gru_backend(v);
}

// The largest model.hidden (a 3H x H GRU weight of 4096 units is 192 MiB).
constexpr int64_t kMaxHidden = 4096;

void Config::validate() const {
  try {
    (void)env.resolve();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const auto& t = train;
  require(model.hidden > 0, "model.hidden must be > 0, got " + std::to_string(model.hidden));
  // A bound that names the memory, before LibTorch's allocator fails with its own text.
  require(model.hidden <= kMaxHidden,
          fmt::format("model.hidden must be at most {}, got {}: one 3H x H GRU weight alone would need {:.3g} GiB",
                      kMaxHidden, model.hidden,
                      3.0 * static_cast<double>(model.hidden) * static_cast<double>(model.hidden) * 4.0 / (1 << 30)));
  require(model.layers > 0, "model.layers must be > 0, got " + std::to_string(model.layers));
  require(model.activation == "tanh" || model.activation == "relu",
          "model.activation must be tanh or relu, got '" + model.activation + "'");
  (void)algorithm_of(t);
  require(model.window >= 1 && model.window <= 1024,
          "model.window must be in [1, 1024], got " + std::to_string(model.window));
  require(model.dropout >= 0 && model.dropout < 1,
          "model.dropout must be in [0, 1), got " + double_text(model.dropout));
  require(std::isfinite(model.log_std_init) && std::abs(model.log_std_init) <= 20,
          "model.log_std_init must be a finite number in [-20, 20] (a log standard deviation), got " +
              double_text(model.log_std_init));
  (void)path_mode_of(model);
  check_gru_backend(model.gru_backend, "model.gru_backend");
  const models::ModelKind kind = model_kind_of(model);
  if (memory_of(model) == models::Memory::kCarried) {
    const char* why = models::is_mlp(kind)
                          ? " has no recurrent state to carry"
                          : " has no carried mode (its BiGRU reads the future of its window; docs/memory.md)";
    require(models::has_carried_memory(kind),
            "model.memory = carried: " + model.kind + why + "; model1, model2 and model4 have one");
    require(algorithm_of(t) == Algorithm::kEpisodic || (t.bptt >= 1 && t.bptt <= t.n_steps),
            "train.bptt must be in [1, train.n_steps = " + std::to_string(t.n_steps) +
                "] (steps of backpropagation through time within one rollout segment), got " +
                std::to_string(t.bptt));
    require(algorithm_of(t) != Algorithm::kPpo || t.ppo_minibatches <= t.num_envs,
            "train.ppo_minibatches must be in [1, train.num_envs = " + std::to_string(t.num_envs) +
                "] with model.memory = carried (a minibatch holds whole env sequences), got " +
                std::to_string(t.ppo_minibatches));
  }
  require(t.bptt >= 1, "train.bptt must be >= 1, got " + std::to_string(t.bptt));
  require(t.ppo_epochs > 0, "train.ppo_epochs must be > 0, got " + std::to_string(t.ppo_epochs));
  require(t.clip_eps > 0 && t.clip_eps < 1,
          "train.clip_eps must be in (0, 1), got " + double_text(t.clip_eps));
  require(t.switch_every >= 0, "train.switch_every must be >= 0, got " + std::to_string(t.switch_every));
  require(t.switch_episodes > 0 && t.switch_episodes <= 1000,
          "train.switch_episodes must be in [1, 1000] (each run's block of comparison seeds), got " +
              std::to_string(t.switch_episodes));
  require(t.switch_threshold >= 0,
          "train.switch_threshold must be >= 0, got " + double_text(t.switch_threshold));
  require(t.episodes > 0, "train.episodes must be > 0, got " + std::to_string(t.episodes));
  require(t.max_env_steps >= 0, "train.max_env_steps must be >= 0, got " + std::to_string(t.max_env_steps));
  require(
      t.seed >= 0 && t.seed <= kMaxTrainingSeed,
      "train.seed must be in [0, " + std::to_string(kMaxTrainingSeed) + "], got " + std::to_string(t.seed));
  require(t.num_envs > 0 && t.num_envs <= kMaxNumEnvs, "train.num_envs must be in [1, " +
                                                           std::to_string(kMaxNumEnvs) + "], got " +
                                                           std::to_string(t.num_envs));
  require(t.n_steps > 0, "train.n_steps must be > 0, got " + std::to_string(t.n_steps));
  require(
      t.ppo_minibatches > 0 && t.ppo_minibatches <= t.num_envs * t.n_steps,
      "train.ppo_minibatches must be in [1, num_envs * n_steps], got " + std::to_string(t.ppo_minibatches));
  require(t.gamma > 0 && t.gamma <= 1, "train.gamma must be in (0, 1], got " + double_text(t.gamma));
  require(t.gae_lambda >= 0 && t.gae_lambda <= 1,
          "train.gae_lambda must be in [0, 1], got " + double_text(t.gae_lambda));
  require(t.lr > 0, "train.lr must be > 0, got " + double_text(t.lr));
  require(t.entropy_coef >= 0, "train.entropy_coef must be >= 0, got " + double_text(t.entropy_coef));
  require(t.value_coef >= 0, "train.value_coef must be >= 0, got " + double_text(t.value_coef));
  require(t.max_grad_norm >= 0, "train.max_grad_norm must be >= 0, got " + double_text(t.max_grad_norm));
  require(t.eval_every >= 0, "train.eval_every must be >= 0, got " + std::to_string(t.eval_every));
  require(t.eval_episodes > 0 && t.eval_episodes <= 1000,
          "train.eval_episodes must be in [1, 1000] (each run's block of evaluation seeds), got " +
              std::to_string(t.eval_episodes));
  require(std::isfinite(t.stop_reward), "train.stop_reward must be a finite number, got " + double_text(t.stop_reward));
  require(t.threads > 0 && t.threads <= 256,
          "train.threads must be in [1, 256], got " + std::to_string(t.threads));
  require(t.update_threads > 0 && t.update_threads <= 64,
          "train.update_threads must be in [1, 64], got " + std::to_string(t.update_threads));
  (void)device_of(t);
  require(t.checkpoint_every_s >= 0,
          "train.checkpoint_every_s must be >= 0, got " + double_text(t.checkpoint_every_s));
  require(t.snapshot_every_steps >= 0,
          "train.snapshot_every_steps must be >= 0, got " + std::to_string(t.snapshot_every_steps));
}

std::string unused_reason(const Config& c, const std::string& key) {
  const models::ModelKind kind = model_kind_of(c.model);
  const std::string& name = c.model.kind;
  const Algorithm algorithm = algorithm_of(c.train);
  auto in = [&](std::initializer_list<const char*> keys) {
    return std::any_of(keys.begin(), keys.end(), [&](const char* k) { return key == k; });
  };
  const bool mlp = models::is_mlp(kind);
  if (in({"model.activation", "model.layers"}) && !mlp)
    return "it applies to the MLPs (baseline, framestack), not to " + name;
  if (in({"model.window"}) && kind == models::ModelKind::kBaseline)
    return "the baseline reads only the newest observation";
  if (in({"model.dropout", "model.gru_backend"}) && mlp)
    return "it applies to the recurrent models, not to " + name;
  if (in({"model.mode", "train.switch_every", "train.switch_episodes", "train.switch_threshold"}) &&
      !models::has_path_modes(kind))
    return "it applies to model4, not to " + name;
  if (in({"train.ppo_epochs", "train.ppo_minibatches", "train.clip_eps", "train.clip_value"}) &&
      algorithm != Algorithm::kPpo &&
      !(models::has_path_modes(kind) && in({"train.clip_eps", "train.clip_value"})))
    return "it applies to train.algorithm = ppo, not " + c.train.algorithm;
  if (in({"model.memory"}) && !models::has_carried_memory(kind))
    return "it applies to model1, model2 and model4, not to " + name;
  if (in({"train.bptt", "model.critic_trains_memory"}) && memory_of(c.model) != models::Memory::kCarried)
    return "it applies to model.memory = carried";
  if (in({"train.num_envs", "train.n_steps", "train.gae_lambda"}) && algorithm == Algorithm::kEpisodic)
    return "train.algorithm = episodic plays one env to the end of each episode";
  return "";
}

}  // namespace exac::io
