#pragma once
// A trained agent, loaded to act one step at a time for a caller outside
// exac's own loops (the Python module, src/python): a checkpoint runs exac's
// native model with its normaliser, as `exac act --checkpoint` does; an
// export runs its TorchScript module, as `exac act --model` does. Each row
// of a batch is one stream (an episode), with its own window of recent
// observations or carried state. No LibTorch here.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "envs/registry.hpp"
#include "src/rl/evaluation.hpp"

namespace exac::deploy {

// What the agent is, from its file.
struct AgentInfo {
  std::string path;
  std::string source;  // "checkpoint" or "export"
  std::string model_kind, memory, mode;
  envs::EnvSettings env;  // the environment it was trained on
  int64_t observation_size = 0, num_actions = 0;
  int64_t window_length = 1;  // observations each decision reads (window memory)
  int64_t state_size = 0;     // carried memory's state per stream (0: none)
  double value_scale = 1.0;   // reward units per unit of the critic's output
  // Continuous actions (docs/continuous.md): the bounds of each value and the
  // Gaussian's log standard deviations, the same in every state.
  bool continuous = false;
  std::vector<double> action_low, action_high, log_std;
  std::vector<std::string> observation_names, action_names;
};

// The recurrent context of `rows` streams, plain data that a caller may copy
// and keep: each stream's last window_length raw observations, oldest
// first, zero-padded after an episode start ([rows, T, F], with the mask
// [rows, T], 1 for real steps), and its carried state ([rows, S]).
struct AgentState {
  int64_t rows = 0;
  std::vector<float> window, mask, carried;
};

class Agent {
 public:
  // A checkpoint (exac train's .pt) or an export (exac export's TorchScript),
  // told apart by their first bytes; mode: model4's bi, uni or dual (empty:
  // the file's own; a checkpoint only). Throws std::runtime_error naming
  // the path for a file that is neither, io::UsageError for a bad mode.
  static std::unique_ptr<Agent> load(const std::string& path, const std::string& mode = "");
  // The name of the environment a checkpoint or export records, read without
  // resolving it (the Python module registers a user's environment under it
  // before load). Throws std::runtime_error naming the path as load does.
  static std::string recorded_env_name(const std::string& path);
  virtual ~Agent() = default;

  const AgentInfo& info() const { return info_; }
  AgentState initial_state(int64_t rows) const;
  // Streams where starts[i] != 0 begin an episode: an empty window, a zero state.
  void reset_rows(AgentState& state, const uint8_t* starts) const;

  // Appends each row's raw observation (obs [rows, F]) to its stream, then
  // runs the policy on every stream: probs [rows, A] (the softmax of the
  // logits; continuous actions: the Gaussian's mean) and values [rows] in
  // reward units. Throws std::invalid_argument
  // when state.rows != rows or the state's sizes do not fit the agent.
  void step(const float* obs, int64_t rows, AgentState& state, float* probs, float* values);

  // Plays whole episodes as `exac evaluate` does (the same episodes and
  // rewards), a checkpoint in the mode it was loaded in.
  virtual rl::EvaluationResult evaluate(const rl::EvaluationRequest& request) = 0;

 protected:
  explicit Agent(AgentInfo info) : info_(std::move(info)) {}
  // One forward on raw windows [rows, T, F] with masks [rows, T] and (carried
  // memory) states [rows, S]; writes probs, values (the critic's own scale)
  // and, with carried memory, the next states into `next`.
  virtual void forward(const float* window, const float* mask, const float* states, int64_t rows,
                       float* probs, float* values, float* next) = 0;

  AgentInfo info_;
};

}  // namespace exac::deploy
