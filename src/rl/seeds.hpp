#pragma once
// Every seed range exac uses, in one place, so that no two purposes share
// episodes: training env i is seeded seed + i (seed < kMaxTrainingSeed), and
// the ranges below start far above any training seed's envs.
#include <cstdint>

namespace exac::rl {

// Periodic evaluations during training (they choose best.pt): episode i of
// the run with seed s is seeded kEvalSeedBase + 1000 s + i.
inline constexpr uint64_t kEvalSeedBase = 500000;
// Model-4's mode comparisons: kSwitchSeedBase + 1000 s + i.
inline constexpr uint64_t kSwitchSeedBase = 700000;
// `exac evaluate` and `exac compare`: episode i is seeded kEvaluateSeed + i.
inline constexpr uint64_t kEvaluateSeed = 1000000;
// `exac explain` and `exac saliency`: kExplainSeed + i.
inline constexpr uint64_t kExplainSeed = 2000000;

// Episode seeds a user gives (exac evaluate, explain) are at most this, so
// that seed + i never wraps around onto training seeds.
inline constexpr uint64_t kMaxEpisodeSeed = uint64_t{1} << 48;

// Generators derived from a seed by xor, so that they never share a stream.
inline constexpr uint64_t kSamplingStream = 0x5eed5a3b1e000000ULL;  // action sampling and shuffling
inline constexpr uint64_t kDropoutStream = 0xd20b0a7ULL;            // dropout masks

}  // namespace exac::rl
