#pragma once
// The typed description of an exac model, without LibTorch: what kind it
// is, which of its paths run, how its GRU is computed and its sizes. Names
// are parsed into it once, at the edges (the config, a checkpoint's header,
// an export's attributes, the command line) and passed inward as it is;
// nothing below the edges compares kind, mode or backend names
// (docs/architecture.md, "The model").
#include <cstdint>
#include <string>
#include <vector>

namespace exac::models {

// baseline: the paper's MLP actor-critic on the newest observation;
// framestack: the same MLPs on the flattened window; model1/model2: a GRU;
// model3: a BiGRU; model4: the Dual-Path model (BiGRU and GRU with LayerNorm).
enum class ModelKind { kBaseline, kFramestack, kModel1, kModel2, kModel3, kModel4 };
const char* model_kind_name(ModelKind kind);
// std::invalid_argument naming the known kinds for another name.
ModelKind parse_model_kind(const std::string& name);
std::vector<std::string> model_kinds();  // every kind's name, in the enum's order
// The MLPs (baseline, framestack): no GRU, no attention, no paths.
inline bool is_mlp(ModelKind kind) { return kind == ModelKind::kBaseline || kind == ModelKind::kFramestack; }
// model4, the only model whose path mode can be chosen (and switched).
inline bool has_path_modes(ModelKind kind) { return kind == ModelKind::kModel4; }

// Which path(s) run: kBi the BiGRU, kUni the GRU, kDual both averaged (an
// ablation of model4). kNone: the MLPs, which have no path; its name is "".
enum class PathMode { kNone, kBi, kUni, kDual };
const char* path_mode_name(PathMode mode);  // "" | "bi" | "uni" | "dual"
// bi, uni or dual; std::invalid_argument for another name (also for "").
PathMode parse_path_mode(const std::string& name);

// How a recurrent model's GRU is computed; the parameters are the same either
// way. kReference: LibTorch's GRU, the paper's equations, what every fast
// path is tested against. kFused: exac's own executor (models/executors/,
// docs/gru_kernels.md). Config and checkpoint names: reference, fused (their
// former names torch and onednn are read as these, in src/io/config.cpp).
enum class GruBackend { kReference, kFused };
const char* gru_backend_name(GruBackend backend);       // "reference" | "fused"
GruBackend parse_gru_backend(const std::string& name);  // std::invalid_argument for another name

// What a recurrent model remembers. kWindow: the paper's design, the GRU
// re-reads the last `window` observations from a zero state at every step.
// kCarried: the GRU takes one step per observation from the state it carried
// from the episode's previous step (zero at the episode's start), and the
// heads read that state; model1, model2 and model4 (docs/memory.md).
enum class Memory { kWindow, kCarried };
const char* memory_name(Memory memory);        // "window" | "carried"
Memory parse_memory(const std::string& name);  // std::invalid_argument for another name
// Whether `kind` has a carried mode: the models with a unidirectional GRU
// (model4 carries its uni path's state, and its bi path reads the newest
// observation from that state). model3's BiGRU alone would have to read the
// episode's future (docs/memory.md, "Which models carry, and why").
inline bool has_carried_memory(ModelKind kind) {
  return kind == ModelKind::kModel1 || kind == ModelKind::kModel2 || kind == ModelKind::kModel4;
}

struct ModelSpec {
  ModelKind kind = ModelKind::kBaseline;
  int64_t observation_size = 4;
  // The action space. Discrete: num_actions choices, a categorical policy
  // over the actor's outputs (logits). Continuous (a Box): num_actions values
  // drawn from a diagonal Gaussian whose mean is the actor's outputs and whose
  // log standard deviations are the state-independent parameter log_std,
  // initialised to log_std_init; actions are clipped to [action_low,
  // action_high] when applied (docs/continuous.md).
  int64_t num_actions = 2;
  bool continuous = false;
  std::vector<double> action_low, action_high;  // continuous: num_actions bounds each
  double log_std_init = 0.0;                    // continuous
  int64_t hidden = 64;
  int64_t layers = 2;  // the MLPs: hidden layers per MLP
  std::string activation = "tanh";
  int64_t window = 8;    // recurrent models and framestack: observations per window
  double dropout = 0.0;  // on the attention context
  // model4's initial path; the other models' own (model1/2 uni, model3 bi,
  // the MLPs none), set by the model whatever is given here.
  PathMode mode = PathMode::kBi;
  GruBackend gru_backend = GruBackend::kReference;  // recurrent models
  Memory memory = Memory::kWindow;                  // recurrent models
  // Carried memory: whether the critic's loss reaches the GRU (and model4's
  // paths). False: the heads read the memory's output with the critic's
  // gradient stopped there, so the memory learns from the actor's loss alone
  // (docs/memory.md, "Value scale"). The forward pass is the same either way.
  bool critic_trains_memory = false;
};

}  // namespace exac::models
