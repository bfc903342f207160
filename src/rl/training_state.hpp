#pragma once
// Internal: everything a resume needs, saved and loaded in one place. A
// checkpoint holds the resolved config, the model (kind, mode, parameter
// shapes), the normaliser, the trainer's counters and schedules, the
// windows, the envs' states with their generators, the sampling generator,
// and in its LibTorch payload the weights, Adam's state and the dropout
// generators. Includes LibTorch.
#include <cstdint>
#include <deque>
#include <string>

#include "src/common/rng.hpp"
#include "src/io/config.hpp"
#include "src/rl/checkpoint.hpp"
#include "src/rl/learner.hpp"
#include "src/rl/records.hpp"
#include "src/rl/rollout.hpp"

namespace exac::rl {

// "Every K episodes": due when `episodes` has reached next; next then moves
// past episodes in steps of period. Never due when period <= 0.
struct EverySchedule {
  int64_t period = 0;
  int64_t next = 0;
  explicit EverySchedule(int64_t p = 0) : period(p), next(p) {}
  bool due(int64_t episodes) {
    if (period <= 0 || episodes < next) return false;
    while (next <= episodes) next += period;
    return true;
  }
};

// The trainer's own counters (Progress less what is derived elsewhere:
// env_steps from the collector, the mode from the model, wall time and the
// recent mean from these).
struct TrainerCounters {
  Progress progress;
  EverySchedule evaluation, switching;
  std::deque<double> recent;  // rewards of the last kRecentEpisodes training episodes
  double wall_offset = 0.0;   // seconds trained before this process
};
inline constexpr size_t kRecentEpisodes = 20;

struct TrainingParts {
  const io::Config& config;
  const Learner& learner;
  const RolloutCollector& collector;
  const TrainerCounters& counters;
  const Progress& progress;  // as Trainer::progress() reports it now
  const Rng& rng;      // action sampling and minibatch shuffling
};
// Writes the checkpoint atomically.
void save_training_state(const std::string& path, const TrainingParts& parts);

// Restores a checkpoint loaded by load_checkpoint into parts built from its
// config. Throws std::runtime_error naming the path.
void restore_training_state(LoadedCheckpoint& checkpoint, Learner& learner, RolloutCollector& collector,
                            TrainerCounters& counters, Rng& rng);

}  // namespace exac::rl
