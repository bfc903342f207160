// RecurrentActorCritic's TorchScript source (ActorCriticImpl::script_source):
// models/recurrent.cpp's reference forward as LibTorch's standard ops, in
// the same order, so that the export agrees with the reference bit for bit
// and with the fused executor to float rounding (tests/deploy_test.cpp, one
// test per model).
#include <fmt/format.h>

#include "models/recurrent.hpp"

namespace exac::models {
namespace {

// The window GRU (WindowGRUImpl::forward_reference) and an attention head
// (AttentionHeadImpl::forward).
constexpr const char* kHelpers = R"TS(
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
)TS";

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

// Carried memory (forward_step): one step of the GRU from the state, then
// what the heads read (carried_read: the state itself, or model4's paths in
// `mode`), then the heads.
std::string carried_source(bool paths, PathMode mode) {
  std::string read = "    e = s\n";
  if (paths) {
    const std::string uni =
        "    hu = torch.layer_norm(s, [s.size(-1)], self.uni_norm_weight, self.uni_norm_bias, 1e-05)\n";
    const std::string bi = fmt::format(
        "    f, fn = torch.gru(x.unsqueeze(1), h.unsqueeze(0), [{}], True, 1, 0.0, False, False, True)\n"
        "    z = torch.zeros_like(h).unsqueeze(0)\n"
        "    r, rn = torch.gru(x.unsqueeze(1), z, [{}], True, 1, 0.0, False, False, True)\n"
        "    hb = torch.cat([f.squeeze(1), r.squeeze(1)], -1)\n"
        "    hb = torch.layer_norm(hb, [hb.size(-1)], self.bi_norm_weight, self.bi_norm_bias, 1e-05)\n"
        "    hb = torch.linear(hb, self.bi_project_weight, self.bi_project_bias)\n",
        gru_args("bi_gru_forward"), gru_args("bi_gru_backward"));
    read = mode == PathMode::kUni  ? uni + "    e = hu\n"
           : mode == PathMode::kBi ? bi + "    e = hb\n"
                                   : bi + uni + "    e = 0.5 * (hb + hu)\n";
  }
  return std::string(kHelpers) + fmt::format(R"TS(
def policy_step(self, x: Tensor, h: Tensor) -> Tuple[Tensor, Tensor, Tensor]:
    out, hn = torch.gru(x.unsqueeze(1), h.unsqueeze(0), [{}], True, 1, 0.0, False, False, True)
    s = out.squeeze(1)
{}    one = torch.ones_like(e.narrow(1, 0, 1))
    logits, temporal, feature = self.head(e.unsqueeze(1), one, x{})
    value, critic_temporal, critic_feature = self.head(e.unsqueeze(1), one, x{})
    return logits, value.squeeze(-1), s
)TS",
                                             gru_args("uni_gru_forward"), read, head_args("actor"),
                                             head_args("critic"));
}

}  // namespace

std::string RecurrentActorCriticImpl::script_source(PathMode mode) const {
  if (carried()) return carried_source(has_path_modes(spec_.kind), mode);
  const ModelSpec& spec = spec_;
  std::string encode = "def encode(self, x: Tensor, mask: Tensor) -> Tensor:\n";
  if (spec.kind == ModelKind::kModel1 || spec.kind == ModelKind::kModel2) {
    encode += path_source("uni", false, false, false, "h");
  } else if (spec.kind == ModelKind::kModel3) {
    encode += path_source("bi", true, false, false, "h");
  } else if (mode == PathMode::kBi) {
    encode += path_source("bi", true, true, true, "h");
  } else if (mode == PathMode::kUni) {
    encode += path_source("uni", false, true, false, "h");
  } else {
    encode += path_source("bi", true, true, true, "hb") + path_source("uni", false, true, false, "hu") +
              "    h = 0.5 * (hb + hu)\n";
  }
  encode += "    return h\n";
  return encode + kHelpers + fmt::format(R"TS(
def policy(self, x: Tensor, mask: Tensor) -> Tuple[Tensor, Tensor, Tensor, Tensor]:
    h = self.encode(x, mask)
    newest = x.select(1, x.size(1) - 1)
    logits, temporal, feature = self.head(h, mask, newest{})
    value, critic_temporal, critic_feature = self.head(h, mask, newest{})
    return logits, value.squeeze(-1), temporal, feature
)TS",
                              head_args("actor"), head_args("critic"));
}

bool RecurrentActorCriticImpl::script_uses(const std::string& parameter, PathMode mode) const {
  // model4 in one mode needs one path; log_std (continuous actions) serves
  // every mode, and carried memory's uni GRU carries the state in every mode.
  if (!has_path_modes(spec_.kind) || mode == PathMode::kDual || parameter == "log_std") return true;
  if (carried() && parameter.rfind("uni_gru", 0) == 0) return true;
  const std::string other = mode == PathMode::kBi ? "uni_" : "bi_";
  return parameter.rfind(other, 0) != 0;
}

}  // namespace exac::models
