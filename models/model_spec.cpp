#include "models/model_spec.hpp"

#include <stdexcept>

namespace exac::models {
namespace {
constexpr const char* kKindNames[] = {"baseline", "framestack", "model1", "model2", "model3", "model4"};
}  // namespace

const char* model_kind_name(ModelKind kind) { return kKindNames[static_cast<int>(kind)]; }

std::vector<std::string> model_kinds() { return {std::begin(kKindNames), std::end(kKindNames)}; }

ModelKind parse_model_kind(const std::string& name) {
  for (size_t i = 0; i < std::size(kKindNames); ++i)
    if (name == kKindNames[i]) return static_cast<ModelKind>(i);
  std::string known;
  for (const char* k : kKindNames) known += (known.empty() ? "" : ", ") + std::string(k);
  throw std::invalid_argument("unknown model '" + name + "' (known: " + known + ")");
}

const char* path_mode_name(PathMode mode) {
  switch (mode) {
    case PathMode::kBi: return "bi";
    case PathMode::kUni: return "uni";
    case PathMode::kDual: return "dual";
    case PathMode::kNone: break;
  }
  return "";
}

PathMode parse_path_mode(const std::string& name) {
  if (name == "bi") return PathMode::kBi;
  if (name == "uni") return PathMode::kUni;
  if (name == "dual") return PathMode::kDual;
  throw std::invalid_argument("model.mode must be bi, uni or dual, got '" + name + "'");
}

const char* gru_backend_name(GruBackend backend) {
  return backend == GruBackend::kFused ? "fused" : "reference";
}

GruBackend parse_gru_backend(const std::string& name) {
  if (name == "fused") return GruBackend::kFused;
  if (name == "reference") return GruBackend::kReference;
  throw std::invalid_argument("model.gru_backend must be fused or reference, got '" + name + "'");
}

const char* memory_name(Memory memory) { return memory == Memory::kCarried ? "carried" : "window"; }

Memory parse_memory(const std::string& name) {
  if (name == "window") return Memory::kWindow;
  if (name == "carried") return Memory::kCarried;
  throw std::invalid_argument("model.memory must be window or carried, got '" + name + "'");
}

}  // namespace exac::models
