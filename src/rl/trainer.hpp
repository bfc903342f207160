#pragma once
// The trainer: collect a rollout -> advantages -> update -> report -> every
// K episodes, switch modes / evaluate. It computes; sinks report. No LibTorch
// in this header, so that the command-line tools compile quickly.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "src/io/config.hpp"
#include "src/rl/records.hpp"

namespace exac::rl {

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
  // Throws io::UsageError for episodes <= 0 or below the episodes already done.
  void set_target_episodes(int64_t episodes);
  // Trains until the target number of episodes, the stop reward, or *stop.
  Outcome run(const std::atomic<bool>* stop = nullptr);

  void save_checkpoint(const std::string& path) const;  // atomic
  const io::Config& config() const;
  const models::ModelSpec& model_spec() const;  // the model's typed description (models/model_spec.hpp)
  Progress progress() const;
  uint32_t parameters_crc() const;  // CRC-32 of every parameter's bytes, in order

 private:
  struct Impl;
  explicit Trainer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace exac::rl
