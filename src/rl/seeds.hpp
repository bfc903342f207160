#pragma once
// Every seed range exac uses, in one place, so that no two purposes share
// episodes: training env i is seeded seed + i (seed < kMaxTrainingSeed), and
// the ranges below start far above any training seed's envs.
#include <cstdint>

namespace exac::rl {

// Periodic evaluations during training (they choose best.pt): episode i of
// the run with seed s is seeded periodic_eval_seed(s) + i; Model-4's mode
// comparisons use mode_switch_seed(s) + i. Each run's block holds 1000
// episodes (train.eval_episodes and train.switch_episodes are at most 1000).
//
// Seeds below kCompactSeeds keep the original compact blocks (500000 +
// 1000 s and 700000 + 1000 s, disjoint from each other and from every
// training env's seed + i below them), so that tests/crc_table.tsv and every
// figure measured with them stay reproducible. From kCompactSeeds on, the
// compact blocks would run into the next range (seed 200's evaluations would
// be seed 0's mode comparisons, seed 500's `exac evaluate`'s episodes), so
// those seeds get blocks at 2^42 and 2^43: disjoint from each other, from
// training seeds (< 2^31 + num_envs) and from the ranges below.
inline constexpr uint64_t kEvalSeedBase = 500000;
inline constexpr uint64_t kSwitchSeedBase = 700000;
inline constexpr uint64_t kCompactSeeds = 200;
inline constexpr uint64_t kEpisodesPerSeedBlock = 1000;
inline constexpr uint64_t periodic_eval_seed(uint64_t s) {
  return (s < kCompactSeeds ? kEvalSeedBase : uint64_t{1} << 42) + kEpisodesPerSeedBlock * s;
}
inline constexpr uint64_t mode_switch_seed(uint64_t s) {
  return (s < kCompactSeeds ? kSwitchSeedBase : uint64_t{1} << 43) + kEpisodesPerSeedBlock * s;
}
static_assert(periodic_eval_seed(kCompactSeeds - 1) + kEpisodesPerSeedBlock <= kSwitchSeedBase);
static_assert(periodic_eval_seed((uint64_t{1} << 31) - 1) + kEpisodesPerSeedBlock <= mode_switch_seed(kCompactSeeds));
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
