#pragma once
// Deployment: checkpoints to TorchScript, and the programs that run an
// export without the rest of exac (act, evaluate --model). No LibTorch here.
#include <cstdint>
#include <iosfwd>
#include <string>

#include "src/rl/evaluation.hpp"

namespace exac::deploy {

// The export self-check's tolerance, relative to max(1, the largest |output|).
inline constexpr double kExportTolerance = 1e-5;

struct ExportResult {
  std::string path, model_kind, mode;
  int64_t window_length = 1;
  uintmax_t bytes = 0;
  double max_difference = 0.0;  // |export - native| over the self-check's outputs
  int64_t checked_windows = 0;
};

// Writes the TorchScript export of a checkpoint (mode empty: the
// checkpoint's own) atomically, after checking on random windows that the
// export reproduces the native model. Throws std::runtime_error (bad
// checkpoint, failed check) or io::UsageError (bad mode, out == checkpoint).
ExportResult export_checkpoint(const std::string& checkpoint, const std::string& out,
                               const std::string& mode);

// Plays an exported model as evaluate_checkpoint plays a checkpoint: same
// environment (the export's own unless the request says otherwise), same
// seeds, same results.
rl::EvaluationResult evaluate_export(const std::string& model_path, const rl::EvaluationRequest& request);

struct ActOptions {
  bool probs =
      false;  // also print the policy (the probabilities, or the mean and standard deviations) and the value
  bool json = false;   // one JSON object per line instead of comma-separated values
  // The value as the critic outputs it, in the scale it was trained in,
  // instead of reward units (train.normalize_rewards scales returns; the
  // export's value_scale attribute, exac evaluate --values' unit).
  bool trained_scale = false;
};

// Reads raw observations from `in`, one per line (comma- or space-separated
// numbers, or a JSON array); a blank line or `reset` starts a new episode. Writes one
// line per observation to `out` and flushes it. A bad line gets one message
// on `err` naming its number and is skipped. Returns the number of bad lines.
int64_t act_stream(const std::string& model_path, std::istream& in, std::ostream& out, std::ostream& err,
                   const ActOptions& options);
// The same from a checkpoint, with exac's native model (the fused GRU kernels
// of model.gru_backend) instead of the TorchScript export; mode empty: the
// checkpoint's own. Throws io::UsageError for an unknown mode.
int64_t act_stream_checkpoint(const std::string& checkpoint, const std::string& mode, std::istream& in,
                              std::ostream& out, std::ostream& err, const ActOptions& options);

}  // namespace exac::deploy
