#include "src/deploy/torchscript.hpp"

#include "src/deploy/export_check.hpp"

#include <fmt/format.h>
#include <torch/torch.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "src/io/files.hpp"
#include "src/version.hpp"

namespace exac::deploy {
namespace {

// Helpers shared by every model. They repeat the native modules' operations
// in the same order, so that outputs agree bit for bit (tested).
constexpr const char* kCommonSource = R"TS(
def check(self, window: Tensor, mask: Tensor):
    assert window.dim() == 3 and window.size(2) == self.observation_size, "exac: expected a window [B, T, " + str(self.observation_size) + "] of raw observations, got " + str(window.size())
    assert mask.dim() == 2 and mask.size(0) == window.size(0) and mask.size(1) == window.size(1), "exac: expected a mask [B, T] matching the window, got " + str(mask.size())

def prepare(self, window: Tensor, mask: Tensor) -> Tuple[Tensor, Tensor]:
    self.check(window, mask)
    x = window.float()
    if self.normalize_inputs:
        z = (x.double() - self.obs_mean) * self.obs_inv_std
        x = torch.clamp(z, -self.obs_clip, self.obs_clip).float()
    return x, mask.float()

def forward(self, window: Tensor, mask: Tensor) -> Tuple[Tensor, Tensor]:
    x, m = self.prepare(window, mask)
    logits, value, temporal, feature = self.policy(x, m)
    return logits, value

def attention(self, window: Tensor, mask: Tensor) -> Tuple[Tensor, Tensor]:
    assert self.model_kind != "baseline" and self.model_kind != "framestack", "exac: the MLP models have no attention"
    x, m = self.prepare(window, mask)
    logits, value, temporal, feature = self.policy(x, m)
    return temporal, feature

# |d target / d raw window|: the greedy action's log-probability, or (continuous) the mean's value `index`.
def saliency_of(self, window: Tensor, mask: Tensor, index: int) -> Tensor:
    self.check(window, mask)
    enabled = torch.is_grad_enabled()
    torch.set_grad_enabled(True)
    w = window.detach().float().requires_grad_(True)
    x, m = self.prepare(w, mask)
    logits, value, temporal, feature = self.policy(x, m)
    if self.continuous:
        target = logits.select(1, index).sum()
    else:
        chosen = logits.argmax(-1, keepdim=True)
        target = torch.log_softmax(logits, -1).gather(1, chosen).sum()
    grads = torch.autograd.grad([target], [w])
    torch.set_grad_enabled(enabled)
    g = grads[0]
    assert g is not None
    return g.abs()
)TS";

// Discrete actions: the greedy action, and the saliency of its log-probability (saliency_of).
constexpr const char* kDiscreteSource = R"TS(
def act(self, window: Tensor, mask: Tensor) -> Tensor:
    x, m = self.prepare(window, mask)
    logits, value, temporal, feature = self.policy(x, m)
    return logits.argmax(-1)

def saliency(self, window: Tensor, mask: Tensor) -> Tensor:
    return self.saliency_of(window, mask, 0)
)TS";

// Continuous actions (a diagonal Gaussian, docs/continuous.md): forward's
// first output is the mean; distribution adds the log standard deviations;
// act is the mean clipped to the bounds (float64, as the env applies it);
// saliency is that of the mean's value `index` (saliency_of).
constexpr const char* kContinuousSource = R"TS(
def act(self, window: Tensor, mask: Tensor) -> Tensor:
    x, m = self.prepare(window, mask)
    mean, value, temporal, feature = self.policy(x, m)
    return torch.max(torch.min(mean.double(), self.action_high), self.action_low)

def distribution(self, window: Tensor, mask: Tensor) -> Tuple[Tensor, Tensor]:
    x, m = self.prepare(window, mask)
    mean, value, temporal, feature = self.policy(x, m)
    return mean, self.log_std.expand_as(mean)

def saliency(self, window: Tensor, mask: Tensor, index: int = 0) -> Tensor:
    assert index >= 0 and index < self.num_actions, "exac: index must name one of the " + str(self.num_actions) + " action values"
    return self.saliency_of(window, mask, index)
)TS";

// The methods of an export with carried memory (docs/memory.md): one step
// on raw observations [B, F] from each row's state [B, S], which is
// initial_state(B) at an episode's start.
constexpr const char* kCarriedSource = R"TS(
def check(self, obs: Tensor, state: Tensor):
    assert obs.dim() == 2 and obs.size(1) == self.observation_size, "exac: expected raw observations [B, " + str(self.observation_size) + "], got " + str(obs.size())
    assert state.dim() == 2 and state.size(0) == obs.size(0) and state.size(1) == self.state_size, "exac: expected a state [B, " + str(self.state_size) + "] matching the observations (initial_state(B) at an episode's start), got " + str(state.size())

def prepare(self, obs: Tensor) -> Tensor:
    x = obs.float()
    if self.normalize_inputs:
        z = (x.double() - self.obs_mean) * self.obs_inv_std
        x = torch.clamp(z, -self.obs_clip, self.obs_clip).float()
    return x

def initial_state(self, batch: int) -> Tensor:
    return torch.zeros([batch, self.state_size])

def forward(self, obs: Tensor, state: Tensor) -> Tuple[Tensor, Tensor, Tensor]:
    self.check(obs, state)
    return self.policy_step(self.prepare(obs), state.float())

)TS";

constexpr const char* kCarriedDiscreteSource = R"TS(
def act(self, obs: Tensor, state: Tensor) -> Tuple[Tensor, Tensor]:
    logits, value, next_state = self.forward(obs, state)
    return logits.argmax(-1), next_state
)TS";

constexpr const char* kCarriedContinuousSource = R"TS(
def act(self, obs: Tensor, state: Tensor) -> Tuple[Tensor, Tensor]:
    mean, value, next_state = self.forward(obs, state)
    return torch.max(torch.min(mean.double(), self.action_high), self.action_low), next_state

def distribution(self, obs: Tensor, state: Tensor) -> Tuple[Tensor, Tensor, Tensor]:
    mean, value, next_state = self.forward(obs, state)
    return mean, self.log_std.expand_as(mean), next_state
)TS";

std::string attr(const std::string& parameter) {
  std::string s = parameter;
  for (char& c : s)
    if (c == '.') c = '_';
  return s;
}

// CRC-32 over every parameter's and buffer's name and bytes: a zip archive
// with flipped bytes in a tensor loads silently otherwise (docs/platform.md).
int64_t tensor_checksum(const torch::jit::Module& m) {
  uint32_t crc = 0;
  auto add = [&crc](const std::string& name, const torch::Tensor& t) {
    const torch::Tensor c = t.detach().to(torch::kCPU).contiguous();
    crc = io::crc32(name.data(), name.size(), crc);
    crc = io::crc32(c.data_ptr(), c.numel() * c.element_size(), crc);
  };
  for (const auto& p : m.named_parameters(/*recurse=*/false)) add(p.name, p.value);
  for (const auto& b : m.named_buffers(/*recurse=*/false)) add(b.name, b.value);
  return static_cast<int64_t>(crc);
}

template <typename T>
T attribute(const torch::jit::Module& m, const std::string& name, const std::string& path) {
  if (!m.hasattr(name))
    throw std::runtime_error("'" + path + "' is TorchScript but not an exac export (no attribute '" + name +
                             "'); make one with exac export");
  return m.attr(name).to<T>();
}

}  // namespace

models::PathMode resolve_mode(const models::ActorCriticImpl& model, const std::string& mode) {
  if (mode.empty()) return model.mode();
  const models::ModelKind kind = model.spec().kind;
  if (!models::has_path_modes(kind))
    throw std::invalid_argument(std::string("model ") + models::model_kind_name(kind) + " has no mode '" + mode +
                                "' (only model4 has modes)");
  try {
    return models::parse_path_mode(mode);
  } catch (const std::invalid_argument&) {
    throw std::invalid_argument("--mode must be bi, uni or dual for model4, got '" + mode + "'");
  }
}

torch::jit::Module build_module(models::ActorCriticImpl& model, const envs::RunningNormalizer* normalizer,
                                const envs::EnvSettings& env, models::PathMode mode, double value_scale) {
  const models::ModelSpec& spec = model.spec();

  torch::jit::Module m("exac.ExportedPolicy");
  for (const auto& p : model.named_parameters()) {
    if (!model.script_uses(p.key(), mode)) continue;
    m.register_parameter(attr(p.key()), p.value().detach().to(torch::kCPU).clone().set_requires_grad(false),
                         /*is_buffer=*/false);
  }
  const int64_t f = spec.observation_size;
  const bool normalize = normalizer != nullptr;
  std::vector<double> mean(f, 0.0), inv(f, 1.0);
  double clip = 0.0;
  if (normalize) {
    for (int64_t j = 0; j < f; ++j) {
      mean[j] = normalizer->mean()[j];
      inv[j] = 1.0 / std::sqrt(normalizer->var()[j] + normalizer->epsilon());  // as RunningNormalizer
    }
    clip = normalizer->clip();
  }
  auto f64 = torch::TensorOptions().dtype(torch::kFloat64);
  m.register_buffer("obs_mean", torch::tensor(mean, f64));
  m.register_buffer("obs_inv_std", torch::tensor(inv, f64));
  m.register_attribute("obs_clip", c10::FloatType::get(), clip);
  m.register_attribute("normalize_inputs", c10::BoolType::get(), normalize);

  c10::List<std::string> names;
  for (const auto& n : envs::observation_names(env)) names.push_back(n);
  nlohmann::json options = nlohmann::json::object();
  for (const auto& [key, value] : env.options) options[key] = value;
  m.register_attribute("exac_version", c10::StringType::get(), std::string(kVersion));
  m.register_attribute("model_kind", c10::StringType::get(), std::string(models::model_kind_name(spec.kind)));
  m.register_attribute("mode", c10::StringType::get(), std::string(models::path_mode_name(mode)));
  m.register_attribute("window_length", c10::IntType::get(), model.window_length());
  m.register_attribute("memory", c10::StringType::get(), std::string(models::memory_name(spec.memory)));
  m.register_attribute("state_size", c10::IntType::get(), model.state_size());
  m.register_attribute("observation_size", c10::IntType::get(), f);
  m.register_attribute("num_actions", c10::IntType::get(), spec.num_actions);
  m.register_attribute("continuous", c10::BoolType::get(), spec.continuous);
  if (spec.continuous) {
    m.register_buffer("action_low", torch::tensor(spec.action_low, f64));
    m.register_buffer("action_high", torch::tensor(spec.action_high, f64));
  }
  m.register_attribute("observation_names", c10::ListType::ofStrings(), names);
  m.register_attribute("env_name", c10::StringType::get(), env.name);
  m.register_attribute("env_options", c10::StringType::get(), options.dump());
  // forward's value times value_scale is in reward units (docs/user-guide.md, "Exporting a model").
  m.register_attribute("value_scale", c10::FloatType::get(), value_scale);

  m.register_attribute("tensor_crc32", c10::IntType::get(), tensor_checksum(m));
  const bool carried = model.state_size() > 0;
  const std::string source = model.script_source(mode) + (carried ? kCarriedSource : kCommonSource) +
                             (spec.continuous ? (carried ? kCarriedContinuousSource : kContinuousSource)
                                              : (carried ? kCarriedDiscreteSource : kDiscreteSource));
  try {
    m.define(source);
  } catch (const std::exception& e) {
    // An exac bug, not a user error: keep the compiler's whole message.
    throw std::logic_error(std::string("internal error: the export's TorchScript does not compile: ") +
                           e.what());
  }
  m.eval();
  return m;
}

std::string load_export_env_name(const std::string& path) {
  check_export_bytes(io::read_file(path), path);
  torch::jit::Module module;
  try {
    module = torch::jit::load(path, torch::kCPU);
  } catch (const std::exception& ex) {
    std::string what = ex.what();
    throw std::runtime_error("cannot load '" + path +
                             "' as a TorchScript module: " + what.substr(0, what.find('\n')));
  }
  return attribute<std::string>(module, "env_name", path);
}

LoadedExport load_export(const std::string& path) {
  LoadedExport e;
  {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw std::runtime_error("cannot open '" + path + "': " + std::strerror(errno));
    char magic[8] = {};
    f.read(magic, sizeof magic);
    if (std::string(magic, f.gcount()) == "EXACCKPT")
      throw std::runtime_error("'" + path +
                               "' is an exac checkpoint, not an export: use --checkpoint, or make an export "
                               "with exac export");
  }
  check_export_bytes(io::read_file(path), path);  // before LibTorch allocates what the file claims
  try {
    e.module = torch::jit::load(path, torch::kCPU);
  } catch (const std::exception& ex) {
    std::string what = ex.what();
    what = what.substr(0, what.find('\n'));
    throw std::runtime_error("cannot load '" + path + "' as a TorchScript module: " + what);
  }
  e.exac_version = attribute<std::string>(e.module, "exac_version", path);
  e.model_kind = attribute<std::string>(e.module, "model_kind", path);
  e.mode = attribute<std::string>(e.module, "mode", path);
  e.window_length = attribute<int64_t>(e.module, "window_length", path);
  e.observation_size = attribute<int64_t>(e.module, "observation_size", path);
  e.num_actions = attribute<int64_t>(e.module, "num_actions", path);
  for (const auto& n : attribute<c10::List<std::string>>(e.module, "observation_names", path))
    e.observation_names.push_back(n);
  if (e.module.hasattr("value_scale")) {
    e.value_scale = attribute<double>(e.module, "value_scale", path);
    e.has_value_scale = true;
    if (!(e.value_scale > 0) || !std::isfinite(e.value_scale))
      throw std::runtime_error("'" + path + "': invalid value_scale in the export");
  }
  const auto env_name = attribute<std::string>(e.module, "env_name", path);
  const auto env_options = attribute<std::string>(e.module, "env_options", path);
  if (attribute<int64_t>(e.module, "tensor_crc32", path) != tensor_checksum(e.module))
    throw std::runtime_error("'" + path + "' is corrupted: its weights do not match their checksum");
  // Exports made before carried memory have neither attribute: window memory.
  if (e.module.hasattr("memory")) {
    e.state_size = attribute<int64_t>(e.module, "state_size", path);
    if (attribute<std::string>(e.module, "memory", path) != (e.state_size > 0 ? "carried" : "window"))
      throw std::runtime_error("'" + path + "': inconsistent export metadata (memory and state_size)");
  }
  // Exports made before continuous actions have no attribute: discrete.
  if (e.module.hasattr("continuous") && attribute<bool>(e.module, "continuous", path)) {
    e.continuous = true;
    auto bounds = [&](const char* name) {
      const auto named = e.module.named_buffers(/*recurse=*/false);
      for (const auto& b : named)
        if (b.name == name) {
          const torch::Tensor t = b.value.to(torch::kDouble).contiguous();
          return std::vector<double>(t.data_ptr<double>(), t.data_ptr<double>() + t.numel());
        }
      throw std::runtime_error("'" + path + "': a continuous export without its " + name);
    };
    e.action_low = bounds("action_low");
    e.action_high = bounds("action_high");
    e.log_std = attribute<torch::Tensor>(e.module, "log_std", path);
    if (static_cast<int64_t>(e.action_low.size()) != e.num_actions ||
        static_cast<int64_t>(e.action_high.size()) != e.num_actions || e.log_std.numel() != e.num_actions)
      throw std::runtime_error("'" + path + "': inconsistent export metadata (action bounds)");
  }
  std::vector<const char*> methods =
      e.state_size > 0 ? std::vector<const char*>{"forward", "act", "initial_state"}
                       : std::vector<const char*>{"forward", "act", "attention", "saliency"};
  if (e.continuous) methods.push_back("distribution");
  for (const char* method : methods)
    if (!e.module.find_method(method))
      throw std::runtime_error("'" + path + "' is not an exac export: it has no method '" + method + "'");
  try {
    std::map<std::string, std::string> overrides;
    const auto options = nlohmann::json::parse(env_options);
    for (auto it = options.begin(); it != options.end(); ++it)
      overrides[it.key()] = it.value().get<std::string>();
    e.env = envs::resolve_env(env_name, overrides);
  } catch (const std::exception& ex) {
    throw std::runtime_error("'" + path + "': invalid environment in the export: " + ex.what());
  }
  if (e.window_length < 1 || e.observation_size < 1 || e.num_actions < 1 || e.state_size < 0 ||
      (e.state_size > 0 && e.window_length != 1) ||
      static_cast<int64_t>(e.observation_names.size()) != e.observation_size)
    throw std::runtime_error("'" + path + "': inconsistent export metadata");
  return e;
}

}  // namespace exac::deploy
