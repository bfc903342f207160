#pragma once
// What exac explain's saliency and its sanity checks take and give, without
// the recording (src/explain/recorder.hpp) or LibTorch: the recorder and the
// checks (src/explain/sanity.hpp) both build on these.
#include <cstdint>
#include <string>
#include <vector>

namespace exac::explain {

struct SaliencyOptions {
  bool gradients = true;   // saliency by the absolute gradient
  bool integrated = true;  // saliency by integrated gradients
  int ig_steps = 50;       // integrated gradients: midpoint Riemann steps from the zero baseline
  int threads = 2;         // saliency batches run on this many model copies
};

// Model randomisation (Adebayo et al. 2018): layers re-initialised in a
// cascade from the heads down to the encoder; after each stage, the mean
// Spearman rank correlation between the trained and the randomised |maps|
// (per step, over the real window entries; steps where either map is
// constant, such as a constant critic's zero gradient, are left out).
struct RankAgreement {
  double rho = 0;     // NaN: not computed, or no step counted
  int64_t steps = 0;  // steps counted
};
struct RandomisationStage {
  std::string randomised;  // the modules this stage re-initialised (the earlier stages' stay random)
  RankAgreement grad_policy, grad_value, ig_policy, ig_value;
};

// Deletion: the top-k inputs by |saliency| (or k random ones) replaced, k = 1..T*F.
struct DeletionCurve {
  std::string ranking;        // gradient | integrated_gradients | random
  // Continuous actions: flips are the steps whose action moves by more than a
  // tenth of its range, drop the mean |change| as a share of the range.
  // The curve's points: k inputs replaced, k = 1..T*F, or (T*F past
  // kMaxDeletionPoints in src/explain/sanity.hpp) that many k evenly spaced from 1 to T*F.
  std::vector<int64_t> k;
  std::vector<double> flips;            // [points]: share of steps whose greedy action changes
  std::vector<double> drop;             // [points]: mean drop of the chosen action's probability
  double flip_area = 0, drop_area = 0;  // means over the points (normalised areas under the curves)
};

struct SanityChecks {
  std::vector<int64_t> rows;          // the recorded steps the checks ran on
  std::string replacement;            // what a deleted input becomes
  std::vector<RandomisationStage> randomisation;
  std::vector<DeletionCurve> deletion;
  bool empty() const { return rows.empty(); }
};

}  // namespace exac::explain
