#pragma once
// The sink that turns a training run into files: config.toml, metrics.csv,
// updates.csv, evals.csv, latest.pt, best.pt and summary.json, with
// train.tensorboard the events file (src/rl/tensorboard_sink.hpp) and with
// train.snapshot_every_steps the kept checkpoints snapshots/steps-N.pt.
#include <chrono>
#include <fstream>
#include <memory>
#include <string>

#include "src/rl/tensorboard_sink.hpp"
#include "src/rl/trainer.hpp"

namespace exac::rl {

class RunDirectory : public TrainerSink {
 public:
  // Fresh run: creates dir; refuses one that already holds a run.
  // Resumed run: cuts the CSV files back to what the checkpoint counted and
  // removes temporary files a killed process left. The caller holds the
  // directory's lock (io::DirectoryLock).
  RunDirectory(std::string dir, const Trainer& trainer, bool resuming);
  // Before a fresh run takes the directory's lock: refuses (io::UsageError) a
  // directory that holds files but no exac run, so that neither the lock
  // file nor a run lands among a user's files. One that holds a run is left
  // to the lock (another process may be training in it) and the constructor.
  static void check_fresh(const std::string& dir);

  void on_episode(const EpisodeRecord& r) override;
  void on_update(const UpdateRecord& r) override;
  void on_eval(const EvalRecord& r, const Trainer& trainer) override;
  void on_switch(const SwitchRecord& r) override;
  void on_iteration(const Trainer& trainer) override;

  // Writes latest.pt and summary.json.
  void finish(const Trainer& trainer, Trainer::Outcome outcome);

  std::string path(const std::string& name) const { return dir_ + "/" + name; }
  // The episodes done when latest.pt was last written (a fresh run writes it at once).
  int64_t checkpointed_episodes() const { return checkpointed_; }

 private:
  void checkpoint(const Trainer& trainer);
  void snapshot_if_due(const Trainer& trainer);
  std::string dir_;
  std::ofstream metrics_, updates_, evals_, switches_;
  bool with_mode_ = false;    // model4: metrics.csv gets a mode column
  bool with_regime_ = false;  // a regime schedule: metrics.csv gets a regime column
  // updates.csv has approx_kl and clipfrac (not a resumed run begun without them)
  bool updates_kl_ = true;
  std::chrono::steady_clock::time_point last_checkpoint_;
  int64_t checkpointed_ = 0;
  double every_s_;
  int64_t snapshot_every_ = 0, next_snapshot_ = 0;  // train.snapshot_every_steps; the env steps due next
  std::unique_ptr<TensorBoardSink> tensorboard_;  // train.tensorboard
};

}  // namespace exac::rl
