#pragma once
// The trainer computes; sinks report. No LibTorch in this header, so that
// the command-line tools compile quickly.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "src/io/config.hpp"
#include "src/rl/mode_switcher.hpp"

namespace exac::rl {

struct EpisodeRecord {
  int64_t episode = 0;    // 1-based count of finished training episodes
  int64_t env_steps = 0;  // env steps taken so far (all envs)
  double reward = 0.0;
  int64_t length = 0;
  double wall_s = 0.0;
  std::string mode;  // model4: the mode that played the episode's last step
};

struct UpdateRecord {
  int64_t update = 0;
  int64_t env_steps = 0;
  double policy_loss = 0.0, value_loss = 0.0, entropy = 0.0;
  double grad_norm = 0.0;  // before clipping
  double explained_variance = 0.0;
};

struct EvalRecord {
  int64_t episode = 0, env_steps = 0;
  double mean_reward = 0.0, std_reward = 0.0;
  bool improved = false;  // a new best mean
};

struct Progress {
  int64_t episodes = 0, env_steps = 0, updates = 0, evals = 0;
  int64_t target_episodes = 0;
  double wall_s = 0.0;
  double best_eval = -1.0;  // -1: none yet
  double last_eval = -1.0;
  double recent_mean = 0.0;  // mean reward of the last (up to) 20 training episodes
  int64_t switches = 0;      // model4: mode switches so far
  int64_t comparisons = 0;   // model4: mode comparisons so far
  std::string mode;          // model4: current mode
};

class Trainer;

class TrainerSink {
 public:
  virtual ~TrainerSink() = default;
  virtual void on_episode(const EpisodeRecord& /*record*/) {}
  virtual void on_update(const UpdateRecord& /*record*/) {}
  virtual void on_eval(const EvalRecord& /*record*/, const Trainer& /*trainer*/) {}
  virtual void on_switch(const SwitchRecord& /*record*/) {}
  // End of a training iteration: the trainer is at a resumable point.
  virtual void on_iteration(const Trainer& /*trainer*/) {}
};

class Trainer {
 public:
  enum class Outcome { kFinished, kReachedStopReward, kInterrupted };

  explicit Trainer(io::Config config);
  // Restores everything a checkpoint holds, to continue exactly.
  static std::unique_ptr<Trainer> resume(const std::string& checkpoint_path);
  ~Trainer();
  Trainer(const Trainer&) = delete;
  Trainer& operator=(const Trainer&) = delete;

  void add_sink(TrainerSink* sink);
  void set_target_episodes(int64_t episodes);
  // Trains until the target number of episodes, the stop reward, or *stop.
  Outcome run(const std::atomic<bool>* stop = nullptr);

  void save_checkpoint(const std::string& path) const;  // atomic
  const io::Config& config() const;
  Progress progress() const;
  uint32_t parameters_crc() const;  // CRC-32 of every parameter's bytes, in order

 private:
  Trainer();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Evaluating a saved checkpoint.
struct EvaluationRequest {
  std::string env_name;  // empty: the checkpoint's own environment
  std::map<std::string, std::string> env_overrides;
  int64_t episodes = 100;
  uint64_t seed = 1000000;  // episode i is seeded seed + i
  bool sample = false;      // sample actions instead of the greedy argmax
};

struct EvaluationResult {
  std::string env_name;
  std::vector<double> rewards;
};

// Throws std::runtime_error for a bad checkpoint, io::UsageError for a bad request.
EvaluationResult evaluate_checkpoint(const std::string& checkpoint_path, const EvaluationRequest& request);

}  // namespace exac::rl
