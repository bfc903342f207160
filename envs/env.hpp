#pragma once
// The one environment interface. Everything outside envs/ steps, saves and
// describes an environment through it; only the registry (registry.cpp)
// names the concrete classes. How to add one: docs/user-guide.md, "Adding an environment".
//
// An abstract class rather than a concept: the trainer, evaluation, explain
// and export choose the environment at run time from a name in a config or a
// checkpoint, so a type known at compile time would have to be erased anyway,
// and one virtual call per step (a few ns) is noise beside the physics.
#include <algorithm>
#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/common/rng.hpp"

namespace exac::envs {

struct StepResult {
  double reward = 0.0;
  bool terminated = false;
  bool truncated = false;
};

// Everything needed to continue an episode exactly (checkpoints).
struct EnvState {
  std::vector<double> physical;  // in state_names() order
  std::vector<double> extra;     // the env's own per-episode values (CartPole: perturbation frequency)
  int64_t steps = 0;             // steps taken in the current episode
  int64_t episodes = 0;          // resets so far
  int64_t lifetime_steps = 0;    // steps since the env was created (CartPole: a step-keyed regime schedule)
  bool needs_reset = true;
  Rng::State rng;
  std::string blob;  // an external environment's own state, opaque bytes (the Python bridge: a pickle)
};

// One variable of an environment's ground truth, as exac explain records it
// beside what the agent saw (docs/explanation_checks.md).
struct GroundTruthVariable {
  std::string name;
  bool observed = true;  // in the observation (perhaps transformed or noisy); false: masked, or a parameter
};

// The physical state's variables, with velocities unobserved when masked
// (is_velocity[i] says which are velocities).
std::vector<GroundTruthVariable> state_variables(const std::vector<std::string>& names,
                                                 const std::vector<bool>& is_velocity, bool mask_velocity);

enum class OptionType { kDouble, kInt, kBool, kString };

struct OptionSpec {
  std::string key;  // as written in [env] of a config and as --env.KEY
  OptionType type;
  std::string help;           // one line, with units
  std::string default_value;  // canonical text (see EnvSettings)
};

// A resolved environment: its registry name and the value of every one of
// its options as canonical text (doubles in their shortest round-trip form,
// booleans as true/false), so that settings compare, print and save exactly.
struct EnvSettings {
  std::string name;
  std::map<std::string, std::string> options;
  bool normalize = false;  // running observation normalisation between env and agent

  // Typed reads for the environment's constructor. Throw std::logic_error for
  // a key the settings lack (a registry bug, not a user error).
  double number(const std::string& key) const;
  int64_t integer(const std::string& key) const;
  bool flag(const std::string& key) const;
  const std::string& text(const std::string& key) const;
};

// The actions an environment takes: one of n (Gymnasium's Discrete(n)), or
// n real values, each in its bounds (Gymnasium's Box(low, high, (n,))).
struct ActionSpace {
  bool continuous = false;
  int n = 0;                      // the number of actions, or of values
  std::vector<double> low, high;  // continuous: the bounds of each value
};

class Env {
 public:
  virtual ~Env() = default;

  virtual int observation_size() const = 0;
  // One name per observed variable, in observation order (figures, exports, tables).
  virtual std::vector<std::string> observation_names() const = 0;
  // One name per discrete action, or per value of a continuous action.
  virtual std::vector<std::string> action_names() const = 0;
  // The policy's outputs either way: the discrete actions, or the values of a continuous one.
  int num_actions() const { return static_cast<int>(action_names().size()); }
  // Discrete unless the environment says otherwise.
  virtual ActionSpace action_space() const { return {false, num_actions(), {}, {}}; }
  bool continuous_actions() const { return action_space().continuous; }
  // The physical state's variables, in Gymnasium's `state` order (reset_to, rollout --init).
  virtual std::vector<std::string> state_names() const = 0;

  // Reseeds the generator (as Gymnasium's reset(seed=...)), then resets.
  virtual void reset(uint64_t seed, float* observation) = 0;
  // Resets with the generator as it is.
  virtual void reset(float* observation) = 0;
  // Resets with the physical state given instead of drawn (the rest as reset()).
  // Throws std::invalid_argument for a wrong count or a non-finite value.
  virtual void reset_to(const std::vector<double>& physical, float* observation) = 0;
  // action in [0, num_actions()); writes observation_size() floats.
  // Throws std::logic_error before reset or after the episode ended, and for
  // an environment of continuous actions.
  virtual StepResult step(int action, float* observation) = 0;
  // A continuous action: num_actions() values, each clipped to its bounds
  // inside the step as Gymnasium's environments clip (what a reward charges
  // for the action is the environment's own rule). Throws std::logic_error
  // as step(int) does, and for an environment of discrete actions;
  // std::invalid_argument for a value that is not finite.
  virtual StepResult step(const double* action, float* observation);

  // The most steps an episode can take: the truncation limit, or the length
  // a task fixes (POPGym's card games end when the deck runs out); 0 where
  // it is not known (a Python environment without spec.max_episode_steps).
  virtual int64_t time_limit() const = 0;

  virtual std::vector<double> physical_state() const = 0;
  // Ground truth for explanations, each variable named, with whether the
  // agent observes it; values in the same order. The physics: the physical
  // state (state_names() order), then the parameters in force that a regime
  // schedule may change. The memory tasks: what the task asks the agent to
  // remember (the card to repeat, the count), not the deck.
  virtual std::vector<GroundTruthVariable> ground_truth_variables() const = 0;
  virtual std::vector<double> ground_truth() const { return physical_state(); }
  // Which regime of a parameter schedule the current episode plays: 0 before
  // the first change, k after the k-th distinct change episode (metrics.csv).
  virtual int64_t regime() const { return 0; }
  // Settings whose fresh environments play the dynamics in force now (a
  // regime schedule collapsed to the current episode's parameters), given
  // this environment's own: what a greedy comparison during training must
  // play to judge the current regime (model4's mode switching).
  virtual EnvSettings settings_in_force(const EnvSettings& own) const { return own; }
  virtual EnvState state() const = 0;
  virtual void set_state(const EnvState& state) = 0;
};

// The options every environment has (the registry adds them to each entry).
struct CommonOptions {
  double noise_std = 0.0;      // sigma of Gaussian noise added to each observation
  bool mask_velocity = false;  // observe no velocities (partially observed variant)
  int64_t max_episode_steps = 500;
  static CommonOptions from(const EnvSettings& settings);
  void validate() const;  // throws std::invalid_argument naming the option
};

// Shared checks of step(): throws std::logic_error before reset or after the
// end, std::invalid_argument for an action out of range; `env` names the class.
void check_step(const char* env, bool needs_reset, int64_t episodes, int action, int num_actions);
// The same for a continuous action of `size` values (finite; clipping is the step's own).
void check_step(const char* env, const EnvState& book, const double* action, int size);
inline void check_step(const char* env, const EnvState& book, int action, int num_actions) {
  check_step(env, book.needs_reset, book.episodes, action, num_actions);
}
// The bookkeeping of a reset: a new episode begins at step 0.
inline void start_episode(EnvState& book) {
  book.steps = 0;
  book.needs_reset = false;
  ++book.episodes;
}
// Throws std::invalid_argument unless `physical` has `size` finite values.
void check_initial_state(const std::vector<double>& physical, size_t size);

// state()/set_state() for an environment whose state is a fixed array of
// physical values, the bookkeeping in `book` (steps, episodes, needs_reset)
// and its generator, with no extras (Acrobot, MountainCar).
template <size_t N>
EnvState save_plain_state(const std::array<double, N>& physical, const EnvState& book, const Rng& rng) {
  EnvState st = book;
  st.physical.assign(physical.begin(), physical.end());
  st.extra.clear();
  st.rng = rng.state();
  return st;
}
// Throws std::invalid_argument (naming `env`) for a state of another shape.
template <size_t N>
void restore_plain_state(const char* env, const EnvState& st, std::array<double, N>& physical, EnvState& book,
                         Rng& rng) {
  if (st.physical.size() != N || !st.extra.empty())
    throw std::invalid_argument(std::string(env) + ": saved state must have " + std::to_string(N) +
                                " physical values and no extra, got " + std::to_string(st.physical.size()) + " and " +
                                std::to_string(st.extra.size()));
  std::copy(st.physical.begin(), st.physical.end(), physical.begin());
  book = st;
  book.physical.clear();
  rng.set_state(st.rng);
}

}  // namespace exac::envs
