#pragma once
// Internal: one rollout of every env (time-major storage and minibatches)
// and the collector that fills it (CleanRL's storage tensors,
// Stable-Baselines3's collect_rollouts). Includes LibTorch.
#include <torch/types.h>

#include <cstdint>
#include <functional>
#include <vector>

#include "envs/registry.hpp"
#include "src/common/rng.hpp"
#include "envs/vector_env.hpp"
#include "models/actor_critic.hpp"
#include "src/rl/window.hpp"

namespace exac::rl {

// A minibatch (or the whole rollout) as tensors, rows = transitions. With
// carried memory (state defined) the rows are whole environment sequences,
// time-major: row l * n + j is step l of the batch's env j, and slice and
// select pick envs, not rows.
struct Minibatch {
  torch::Tensor windows;     // [B, T, F] what the policy saw (carried: T = 1)
  torch::Tensor masks;       // [B, T]
  torch::Tensor actions;     // [B, 1] int64, or (continuous actions) [B, A] float: the values sampled
  torch::Tensor advantages;  // [B]
  torch::Tensor returns;     // [B]
  torch::Tensor logp;        // [B] log-probability of the action when it was taken
  torch::Tensor values;      // [B] V(s) when the action was taken
  torch::Tensor starts;      // carried: [L, n], 1 where an episode begins (the state is zeroed first)
  torch::Tensor state;       // carried: [n, S], each env's state at the segment's start

  bool sequences() const { return state.defined(); }
  // What slice and select count: rows, or (carried) envs.
  int64_t units() const { return sequences() ? state.size(0) : actions.size(0); }
  Minibatch slice(int64_t start, int64_t length) const;
  Minibatch select(const torch::Tensor& index) const;  // index_select on every tensor
  // The model's output for this batch: forward(windows, masks), or carried
  // memory's forward_sequence through at most bptt steps.
  models::PolicyOutput forward(models::ActorCriticImpl& net, int64_t bptt) const;
  // The same through the named path(s) whatever net's mode is.
  models::PolicyOutput forward_mode(models::ActorCriticImpl& net, int64_t bptt, models::PathMode mode) const;
};

// Time-major [steps, N] storage: index t * N + i is env i's step t.
struct Rollout {
  int64_t steps = 0;  // steps filled
  int num_envs = 0, window = 1, features = 0;
  std::vector<float> windows;  // [steps, N, T, F]
  std::vector<float> masks;    // [steps, N, T]
  std::vector<float> values, next_values, rewards, logp;
  std::vector<int64_t> actions;
  // Continuous actions (action_size > 0): [steps, N, A] the values sampled,
  // before the clipping to the env's bounds that stepped it.
  int64_t action_size = 0;
  std::vector<float> action_values;
  std::vector<uint8_t> terminated, ended;  // ended = terminated or truncated
  std::vector<float> advantages, returns;  // compute_advantages fills them
  // Carried memory (state_size > 0): where episodes begin, and each env's state at step 0.
  int64_t state_size = 0;
  std::vector<float> starts;         // [steps, N]
  std::vector<float> initial_state;  // [N, S]

  int64_t rows() const { return steps * num_envs; }
  void resize(int64_t max_steps);  // storage for up to max_steps steps
  // Every row as tensors on device (CPU: views of this storage, no copy).
  Minibatch tensors(const torch::Device& device);
};

// Fills rollout.advantages and rollout.returns by GAE(lambda) over the
// rollout (src/rl/returns.hpp), z-scores the advantages when normalize is set
// (the paper's advantage normalisation), and returns the explained variance
// of the rollout's values (measured before the z-score).
double compute_advantages(Rollout& rollout, double gamma, double lambda, bool normalize);

// Fisher-Yates with the given generator (saved in checkpoints).
void shuffle_rows(std::vector<int64_t>& order, Rng& rng);

// Steps a VectorEnv with a policy: normalises (updating the running
// statistics), windows, samples actions, keeps episode returns, and
// bootstraps truncated episodes from V(final observation), never terminated
// ones. Owns the envs, the window and the normaliser.
class RolloutCollector {
 public:
  // reward, length and regime (envs::Env::regime) of a finished episode; called once per episode, in env order.
  using EpisodeEnd = std::function<void(double reward, int64_t length, int64_t regime)>;

  RolloutCollector(const envs::EnvSettings& env, int num_envs, uint64_t seed, int window);
  void reset();  // every env's first reset (env i seeded seed + i)

  // Fills `out` with up to max_steps steps of every env (until_first_env_ends:
  // stops after the step that ends env 0's episode, the paper's episodic
  // update). The model acts in eval mode without gradients and is put back in
  // training mode.
  void collect(models::ActorCriticImpl& model, const torch::Device& device, int64_t max_steps,
               bool until_first_env_ends, Rng& rng, Rollout& out, const EpisodeEnd& on_episode_end);

  // Rewards stored in rollouts become r / sqrt(var(G) + 1e-8), clipped to
  // +-10, where G = gamma G + r is each env's running discounted return and
  // var its running variance over all envs (Stable-Baselines3's VecNormalize
  // with norm_reward). Episode returns reported to the caller stay raw.
  // Without it a shared encoder sees value gradients of returns near
  // -1 / (1 - gamma) that the gradient clip scales the policy's gradient
  // down under (Acrobot, MountainCar: -1 per step).
  void enable_reward_scaling(double gamma);

  int num_envs() const { return num_envs_; }
  int64_t env_steps() const { return env_steps_; }  // all envs, since the run started
  const envs::RunningNormalizer* normalizer() const { return normalize_ ? &normalizer_ : nullptr; }
  const envs::Env& env(int i) const { return venv_.env(i); }

  // Training state (checkpoints).
  struct State {
    std::vector<float> carried;  // carried memory: [N, S] (empty before the first collection)
    std::vector<uint8_t> fresh;  // carried memory: [N], 1 where the next step begins an episode
    int64_t env_steps = 0;
    envs::RunningNormalizer normalizer;
    std::vector<float> window_data, window_mask;
    std::vector<envs::EnvState> envs;
    std::vector<float> observations;  // [N, F]
    std::vector<double> episode_returns;
    std::vector<int64_t> episode_lengths;
    bool reward_scaling = false;
    envs::RunningNormalizer return_stats;  // of G, size 1
    std::vector<double> discounted_returns;  // G per env
  };
  State state() const;
  void set_state(const State& state);  // throws std::invalid_argument on a size mismatch

 private:
  // windows [rows, T, F], masks [rows, T] (host memory, not copied on CPU)
  models::PolicyValue forward(models::ActorCriticImpl& model, const torch::Device& device, float* windows,
                              float* masks, int64_t rows) const;
  // Carried memory: obs [rows, F] from the states [rows, S]; the next states into next (may be null).
  models::PolicyValue forward_carried(models::ActorCriticImpl& model, const torch::Device& device, float* obs,
                                      float* states, int64_t rows, float* next) const;
  void prepare(const float* raw, float* out, int rows, bool update_stats);
  // Carried memory: sizes the states at the first collection (zero: every
  // env begins an episode) and checks them after a resume.
  void begin_carried(int64_t state_size, int window);
  // V of the window each env would see after `obs`, for the rows in envs_to_peek.
  void peek_values(models::ActorCriticImpl& model, const torch::Device& device,
                   const std::vector<int>& envs_to_peek, const std::function<const float*(int)>& obs,
                   float* values_out);
  // Step t's actions, log-probabilities, (scaled) rewards and ends into out,
  // after VectorEnv::step; finished episodes go to on_episode_end and the
  // envs whose episode was truncated into truncated_envs. True when env 0's
  // episode ended.
  bool record_step(int64_t t, const float* logp, Rollout& out, std::vector<int>& truncated_envs,
                   const EpisodeEnd& on_episode_end);
  // Chooses step t's actions from the policy into out (actions or
  // action_values) and logp [N], and steps the envs with them.
  void act(int64_t t, const models::PolicyValue& policy, const torch::Tensor& log_std, Rng& rng, Rollout& out,
           float* logp);
  // next_values of steps 0 .. t - 1 where the episode goes on: V of the next
  // step's window, for the last step V of the window each env sees next.
  void bootstrap(models::ActorCriticImpl& model, const torch::Device& device, int64_t t, Rollout& out);

  bool normalize_;
  int num_envs_, window_, features_;
  envs::VectorEnv venv_;
  ObservationWindow obs_window_;
  envs::RunningNormalizer normalizer_;
  std::vector<double> ep_return_;
  std::vector<int64_t> ep_length_;
  int64_t env_steps_ = 0;
  bool reward_scaling_ = false;
  double reward_gamma_ = 0.99;
  envs::RunningNormalizer return_stats_{1};
  std::vector<double> discounted_;   // G per env
  std::vector<float> scratch_g_;     // G as floats, one row per env
  std::vector<float> peek_w_, peek_m_;  // scratch
  int64_t state_size_ = 0;              // carried memory: the model's, from the first collection
  std::vector<float> carried_;          // [N, S] each env's carried state
  std::vector<uint8_t> fresh_;          // [N] the next step begins an episode
  std::vector<float> peek_s_;           // scratch states
  std::vector<int> act_;                // scratch: discrete actions [N]
  std::vector<double> applied_;         // scratch: continuous actions as clipped [N, A]
  envs::ActionSpace action_space_;      // the envs', read once (bounds for clipping)
};

}  // namespace exac::rl
