#pragma once
// The names of the files in a run directory (exac train --out; the user
// guide's "A run directory" lists what each holds), in one place: the
// trainer's sink writes them, the command line prints them, exac compare and
// explain read them, and the output-file guard protects them. No LibTorch.
#include <array>

namespace exac::io::run_files {

inline constexpr const char* kConfig = "config.toml";     // the resolved configuration
inline constexpr const char* kMetrics = "metrics.csv";    // one row per finished training episode
inline constexpr const char* kUpdates = "updates.csv";    // one row per update
inline constexpr const char* kEvals = "evals.csv";        // one row per periodic greedy evaluation
inline constexpr const char* kSwitches = "switches.csv";  // model4: one row per mode comparison
inline constexpr const char* kSummary = "summary.json";   // counters, timings, parameters' CRC
inline constexpr const char* kLatest = "latest.pt";       // the checkpoint a resume starts from
inline constexpr const char* kBest = "best.pt";           // the best evaluated checkpoint
// train.snapshot_every_steps: the folder of kept checkpoints, snapshots/steps-N.pt (N: the run's env steps).
inline constexpr const char* kSnapshots = "snapshots";
// Written beside the run's files by exac compare: the run's evaluation.
inline constexpr const char* kCompareEval = "eval.json";

// train.tensorboard: the events file, events.out.tfevents.SECONDS.HOST (src/io/tensorboard.hpp).
inline constexpr const char* kEventsPrefix = "events.out.tfevents.";

// Every file exac train writes into a run directory (besides the events file).
inline constexpr std::array<const char*, 8> kAll = {kConfig, kMetrics, kUpdates, kEvals,
                                                    kSwitches, kSummary, kLatest, kBest};

}  // namespace exac::io::run_files
