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

def gru(self, x: Tensor, w_ih: Tensor, w_hh: Tensor, b_ih: Tensor, b_hh: Tensor) -> Tensor:
    hx = torch.zeros([1, x.size(0), w_hh.size(1)], dtype=x.dtype, device=x.device)
    out, hn = torch.gru(x, hx, [w_ih, w_hh, b_ih, b_hh], True, 1, 0.0, False, False, True)
    return out

def window_gru(self, x: Tensor, mask: Tensor, w_ih: Tensor, w_hh: Tensor, b_ih: Tensor, b_hh: Tensor) -> Tensor:
    b = x.size(0)
    t = x.size(1)
    length = mask.sum(1).long()
    if int(length.min()) == t:
        return self.gru(x, w_ih, w_hh, b_ih, b_hh)
    shift = (t - length).unsqueeze(1)
    steps = torch.arange(t, device=x.device).unsqueeze(0)
    to_left = (steps + shift).remainder(t)
    to_right = (steps - shift + t).remainder(t)
    left = x.gather(1, to_left.unsqueeze(-1).expand([b, t, x.size(2)]))
    out_left = self.gru(left, w_ih, w_hh, b_ih, b_hh)
    return out_left.gather(1, to_right.unsqueeze(-1).expand([b, t, out_left.size(2)]))

def head(self, h: Tensor, mask: Tensor, newest: Tensor, score_w: Tensor, score_b: Tensor, feature_w: Tensor, feature_b: Tensor, hidden_w: Tensor, hidden_b: Tensor, out_w: Tensor, out_b: Tensor) -> Tuple[Tensor, Tensor, Tensor]:
    scores = torch.linear(h, score_w, score_b).squeeze(-1).float().masked_fill(mask <= 0, float("-inf"))
    alpha = torch.softmax(scores, 1)
    c = (alpha.unsqueeze(-1) * h.float()).sum(1)
    beta = torch.softmax(torch.linear(c, feature_w, feature_b).float(), -1)
    z = torch.cat([c, float(newest.size(1)) * beta * newest], -1)
    out = torch.linear(torch.tanh(torch.linear(z, hidden_w, hidden_b)), out_w, out_b).float()
    return out, alpha, beta

def forward(self, window: Tensor, mask: Tensor) -> Tuple[Tensor, Tensor]:
    x, m = self.prepare(window, mask)
    logits, value, temporal, feature = self.policy(x, m)
    return logits, value

def act(self, window: Tensor, mask: Tensor) -> Tensor:
    x, m = self.prepare(window, mask)
    logits, value, temporal, feature = self.policy(x, m)
    return logits.argmax(-1)

def attention(self, window: Tensor, mask: Tensor) -> Tuple[Tensor, Tensor]:
    assert self.model_kind != "baseline" and self.model_kind != "framestack", "exac: the MLP models have no attention"
    x, m = self.prepare(window, mask)
    logits, value, temporal, feature = self.policy(x, m)
    return temporal, feature

def saliency(self, window: Tensor, mask: Tensor) -> Tensor:
    self.check(window, mask)
    enabled = torch.is_grad_enabled()
    torch.set_grad_enabled(True)
    w = window.detach().float().requires_grad_(True)
    x, m = self.prepare(w, mask)
    logits, value, temporal, feature = self.policy(x, m)
    chosen = logits.argmax(-1, keepdim=True)
    target = torch.log_softmax(logits, -1).gather(1, chosen).sum()
    grads = torch.autograd.grad([target], [w])
    torch.set_grad_enabled(enabled)
    g = grads[0]
    assert g is not None
    return g.abs()
)TS";

std::string attr(const std::string& parameter) {
  std::string s = parameter;
  for (char& c : s)
    if (c == '.') c = '_';
  return s;
}

std::string gru_args(const std::string& prefix) {
  return fmt::format("self.{0}_weight_ih_l0, self.{0}_weight_hh_l0, self.{0}_bias_ih_l0, self.{0}_bias_hh_l0",
                     prefix);
}

std::string head_args(const std::string& name) {
  std::string s;
  for (const char* layer : {"score", "feature", "hidden", "out"})
    s += fmt::format(", self.{0}_{1}_weight, self.{0}_{1}_bias", name, layer);
  return s;
}

// The statements of encode() for one path of a recurrent model.
std::string path_source(const std::string& path, bool bidirectional, bool norm, bool project,
                        const std::string& out) {
  std::string s =
      fmt::format("    {} = self.window_gru(x, mask, {})\n", out, gru_args(path + "_gru_forward"));
  if (bidirectional)
    s += fmt::format("    {0} = torch.cat([{0}, self.gru(x.flip([1]), {1}).flip([1])], -1)\n", out,
                     gru_args(path + "_gru_backward"));
  if (norm)
    s += fmt::format(
        "    {0} = torch.layer_norm({0}, [{0}.size(-1)], self.{1}_norm_weight, self.{1}_norm_bias, 1e-05)\n",
        out, path);
  if (project)
    s += fmt::format("    {0} = torch.linear({0}, self.{1}_project_weight, self.{1}_project_bias)\n", out,
                     path);
  return s;
}

std::string baseline_source(const models::ModelSpec& spec) {
  const std::string act = spec.activation == "relu" ? "torch.relu" : "torch.tanh";
  auto mlp = [&](const std::string& name, const std::string& var) {
    std::string s = fmt::format("    {} = s\n", var);
    for (int64_t i = 0; i < spec.layers; ++i)
      s += fmt::format("    {0} = {1}(torch.linear({0}, self.{2}_{3}_weight, self.{2}_{3}_bias))\n", var, act,
                       name, 2 * i);
    s += fmt::format("    {0} = torch.linear({0}, self.{1}_{2}_weight, self.{1}_{2}_bias)\n", var, name,
                     2 * spec.layers);
    return s;
  };
  return std::string("def policy(self, x: Tensor, mask: Tensor) -> Tuple[Tensor, Tensor, Tensor, Tensor]:\n") +
         (spec.kind == "framestack" ? "    s = (x * mask.unsqueeze(2)).reshape([x.size(0), x.size(1) * x.size(2)])\n"
                                    : "    s = x.select(1, x.size(1) - 1)\n") +
         mlp("actor", "a") + mlp("critic", "v") +
         "    none = torch.empty([0], dtype=x.dtype, device=x.device)\n"
         "    return a, v.squeeze(-1), none, none\n";
}

std::string recurrent_source(const models::ModelSpec& spec, const std::string& mode) {
  std::string encode = "def encode(self, x: Tensor, mask: Tensor) -> Tensor:\n";
  if (spec.kind == "model1" || spec.kind == "model2") {
    encode += path_source("uni", false, false, false, "h");
  } else if (spec.kind == "model3") {
    encode += path_source("bi", true, false, false, "h");
  } else if (mode == "bi") {
    encode += path_source("bi", true, true, true, "h");
  } else if (mode == "uni") {
    encode += path_source("uni", false, true, false, "h");
  } else {
    encode += path_source("bi", true, true, true, "hb") + path_source("uni", false, true, false, "hu") +
              "    h = 0.5 * (hb + hu)\n";
  }
  encode += "    return h\n";
  return encode + fmt::format(R"TS(
def policy(self, x: Tensor, mask: Tensor) -> Tuple[Tensor, Tensor, Tensor, Tensor]:
    h = self.encode(x, mask)
    newest = x.select(1, x.size(1) - 1)
    logits, temporal, feature = self.head(h, mask, newest{})
    value, critic_temporal, critic_feature = self.head(h, mask, newest{})
    return logits, value.squeeze(-1), temporal, feature
)TS",
                              head_args("actor"), head_args("critic"));
}

// Parameters the exported mode uses (model4 in one mode needs one path).
bool used(const std::string& parameter, const models::ModelSpec& spec, const std::string& mode) {
  if (spec.kind != "model4" || mode == "dual") return true;
  const std::string other = mode == "bi" ? "uni_" : "bi_";
  return parameter.rfind(other, 0) != 0;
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

torch::jit::Module build_module(models::ActorCriticImpl& model, const envs::RunningNormalizer* normalizer,
                                const envs::EnvSettings& env, const std::string& mode_in, double value_scale) {
  const models::ModelSpec& spec = model.spec();
  std::string mode = mode_in.empty() ? model.mode() : mode_in;
  if (spec.kind == "model4") {
    if (mode != "bi" && mode != "uni" && mode != "dual")
      throw std::invalid_argument("--mode must be bi, uni or dual for model4, got '" + mode + "'");
  } else if (!mode_in.empty() && mode_in != model.mode()) {
    throw std::invalid_argument("model " + spec.kind + " has no mode '" + mode_in +
                                "' (only model4 has modes)");
  }

  torch::jit::Module m("exac.ExportedPolicy");
  for (const auto& p : model.named_parameters()) {
    if (!used(p.key(), spec, mode)) continue;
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
  m.register_attribute("model_kind", c10::StringType::get(), spec.kind);
  const bool mlp = spec.kind == "baseline" || spec.kind == "framestack";
  m.register_attribute("mode", c10::StringType::get(), mlp ? std::string() : mode);
  m.register_attribute("window_length", c10::IntType::get(), model.window_length());
  m.register_attribute("observation_size", c10::IntType::get(), f);
  m.register_attribute("num_actions", c10::IntType::get(), spec.num_actions);
  m.register_attribute("observation_names", c10::ListType::ofStrings(), names);
  m.register_attribute("env_name", c10::StringType::get(), env.name);
  m.register_attribute("env_options", c10::StringType::get(), options.dump());
  // forward's value times value_scale is in reward units (docs/user-guide.md, "Exporting a model").
  m.register_attribute("value_scale", c10::FloatType::get(), value_scale);

  m.register_attribute("tensor_crc32", c10::IntType::get(), tensor_checksum(m));
  const std::string source =
      (mlp ? baseline_source(spec) : recurrent_source(spec, mode)) + kCommonSource;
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
  for (const char* method : {"forward", "act", "attention", "saliency"})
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
  if (e.window_length < 1 || e.observation_size < 1 || e.num_actions < 1 ||
      static_cast<int64_t>(e.observation_names.size()) != e.observation_size)
    throw std::runtime_error("'" + path + "': inconsistent export metadata");
  return e;
}

}  // namespace exac::deploy
