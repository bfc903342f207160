#pragma once
// Internal to exac explain, with LibTorch: saliency maps of a batch of
// windows, and the checks that need the model (model randomisation and
// deletion; docs/explanation_checks.md). The recorder calls these; the tests
// call them on models built to a known answer.
#include <torch/types.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "models/actor_critic.hpp"
#include "src/explain/checks.hpp"

namespace exac::explain {

// The model's input for a set of steps: windows [S, T, F], masks [S, T], and
// the chosen (greedy) action of each [S] (int64). For a model with carried
// memory (docs/memory.md), `initial` [S, state] is the state the episode had
// reached before each window's first step (zeros where the window holds the
// episode's start), and the window is the last T observations, the horizon
// of the explanation; undefined for a window model.
// Continuous actions: value_index >= 0 names the action value whose mean
// stands for the decision (chosen is then unused), and low/high its bounds.
struct CheckInputs {
  torch::Tensor windows, masks, chosen, initial;
  int64_t value_index = -1;
  double low = 0.0, high = 0.0;
};

// The model's output at each window's newest step: model.forward for a
// window model; for carried memory, the state carried from `initial` through
// the window's real steps (reset at an episode's first step, the masked
// steps before it skipped), gradients flowing through every step.
models::PolicyOutput window_forward(models::ActorCriticImpl& model, const torch::Tensor& windows,
                                    const torch::Tensor& masks, const torch::Tensor& initial);

// Saliency maps [S, T, F] as Recording holds them; a method not asked for stays empty.
struct SaliencyMaps {
  std::vector<float> grad_policy, grad_value, ig_policy, ig_value;
};

// Maps of rows [begin, end) of `in`, written at those rows of `out` (sized by
// the caller to rows * T * F for each method in o.gradients / o.integrated).
// on_rows (may be empty) gets the rows of each finished batch.
void saliency_rows(models::ActorCriticImpl& model, const CheckInputs& in, int64_t begin, int64_t end,
                   const SaliencyOptions& o, SaliencyMaps& out, const std::function<void(int64_t)>& on_rows = {});

// The cascade of model randomisation, top down: stage k lists the parameter
// names re-initialised at stage k (the stages before it stay randomised).
// Heads (the modules `actor` and `critic`) go first, one layer per stage
// from the output down, both heads together; then the encoder's kinds of
// module (projection, LayerNorm, GRU; every path at once), last first.
struct CascadeStage {
  std::string label;                // module names, e.g. "actor.out, critic.out"
  std::vector<std::string> params;  // full parameter names
};
std::vector<CascadeStage> cascade(models::ActorCriticImpl& model);

// Re-initialises the named parameters, each from its own generator seeded
// from `seed` and its name (so a cascade is the same however it is run):
// U(-1/sqrt(fan_in), 1/sqrt(fan_in)), fan_in = size(1) for matrices and
// size(0) for vectors (LibTorch's default for Linear and GRU weights).
void randomise(models::ActorCriticImpl& model, const std::vector<std::string>& params, uint64_t seed);

// For each cumulative stage of `stages`, the rank correlation of the maps of a
// copy of `model` with stages 0..k randomised against `trained` (the model's
// own maps of `in`). Runs the stages on o.threads threads.
std::vector<RandomisationStage> randomisation_check(models::ActorCriticImpl& model, const CheckInputs& in,
                                                    const SaliencyMaps& trained,
                                                    const std::vector<CascadeStage>& stages,
                                                    const SaliencyOptions& o, uint64_t seed);

// Deletion curves: for each ranking (a name and its maps [S, T, F]; higher
// |value| first) and for k random real inputs (drawn with `seed`), the top-k
// real window entries of each row are set to replacement[variable], k = 1..T*F
// (a row with fewer real entries keeps all of them replaced), and the greedy
// action and the chosen action's probability compared with the unmodified window.
// Continuous actions (in.value_index >= 0): the applied value (the mean
// clipped to [low, high]) instead; a curve's flips are then the steps whose
// value moves by more than a tenth of the range, its drop the mean |change|
// as a share of the range (in action units where the range is unbounded).
// A window or horizon of T*F inputs past kMaxDeletionPoints is measured at
// that many k, evenly spaced from 1 to T*F (deletion_points): every point
// costs a forward pass over the checked rows, and over a carried model's
// horizon of K steps the inputs grow with K, so all of them would cost
// O(K^2) (K = 415: 1660 points, minutes). on_curve is called after each curve.
constexpr int64_t kMaxDeletionPoints = 128;
std::vector<int64_t> deletion_points(int64_t inputs);
std::vector<DeletionCurve> deletion_curves(
    models::ActorCriticImpl& model, const CheckInputs& in,
    const std::vector<std::pair<std::string, const std::vector<float>*>>& rankings,
    const std::vector<float>& replacement, uint64_t seed, const std::function<void()>& on_curve = {});

}  // namespace exac::explain
