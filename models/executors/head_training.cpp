// The attention heads' training forward and backward by hand
// (head_training in fused_heads.hpp; docs/gru_kernels.md): one autograd
// function per head instead of a few dozen LibTorch ops with autograd, with
// the paths' projections folded into the attention as on the inference path.
// The products go through at::mm (OpenBLAS), the loops over the window's
// steps are plain loops over Eigen rows.
#include <torch/torch.h>

#include <Eigen/Core>
#include <functional>

#include "models/executors/fused_heads.hpp"
#include "models/executors/kernels.hpp"

namespace exac::models {
namespace {

using Row = Eigen::Map<Eigen::RowVectorXf>;
using ConstRow = Eigen::Map<const Eigen::RowVectorXf>;

// Inputs of HeadFunction, in its TensorList: the head's own tensors first,
// then per part its states and, where it has one, its projection.
enum Slot : size_t {
  kNewest,   // [B, F]
  kMask,     // [B, T] float, no gradient
  kKeep,     // [B, H] dropout mask scaled by 1 / (1 - p), or [0] without dropout; no gradient
  kScoreW,   // [1, H]
  kScoreB,   // [1]
  kFeatureW, // [F, H]
  kFeatureB, // [F]
  kHiddenW,  // [H, H + F]
  kHiddenB,  // [H]
  kOutW,     // [O, H]
  kOutB,     // [O]
  kParts     // states [B, T, W], then project weight [H, W] and bias [H] if it has one
};

struct PartLayout {
  size_t states;   // index of the states in the inputs
  size_t project;  // index of the projection's weight (its bias follows), or 0 for none
  float weight;
};

std::vector<PartLayout> layout(const std::vector<int64_t>& has_project, const std::vector<double>& weights) {
  std::vector<PartLayout> out;
  size_t next = kParts;
  for (size_t p = 0; p < weights.size(); ++p) {
    PartLayout l{next, has_project[p] ? next + 1 : 0, static_cast<float>(weights[p])};
    next += has_project[p] ? 3 : 1;
    out.push_back(l);
  }
  return out;
}

// What a part's states are scored with: v = P^T w_a and c0 = w_a . b_P for a
// projected part (w_a . (P s + b) = v . s + c0), else v = w_a and c0 = 0.
std::pair<torch::Tensor, float> folded_score(const torch::autograd::variable_list& in, const PartLayout& l) {
  const torch::Tensor wa = in[kScoreW].reshape({-1});
  if (l.project == 0) return {wa, 0.0f};
  return {at::mv(in[l.project].t(), wa).contiguous(), at::dot(in[l.project + 1], wa).item<float>()};
}

class HeadFunction : public torch::autograd::Function<HeadFunction> {
 public:
  // Returns {out [B, O], alpha [B, T], beta [B, F]}; alpha and beta carry no gradient.
  static torch::autograd::variable_list forward(torch::autograd::AutogradContext* ctx, at::TensorList inputs,
                                                const std::vector<int64_t>& has_project,
                                                const std::vector<double>& weights) {
    torch::autograd::variable_list in;
    for (const auto& t : inputs) in.push_back(t.contiguous());
    const auto parts = layout(has_project, weights);
    const int64_t b = in[kMask].size(0), t = in[kMask].size(1), f = in[kNewest].size(1);
    const float* mask = in[kMask].data_ptr<float>();
    // eq. 17: alpha = softmax over real steps of b_a + sum_p weight_p (v_p . s_pt + c0_p).
    torch::Tensor alpha = torch::full({b, t}, in[kScoreB].item<float>());
    float* al = alpha.data_ptr<float>();
    torch::autograd::variable_list folded;  // v_p, kept for the backward pass
    for (const auto& l : parts) {
      const auto [v, c0] = folded_score(in, l);
      folded.push_back(v);
      const int64_t w = in[l.states].size(2);
      const float* s = in[l.states].data_ptr<float>();
      const ConstRow vr(v.data_ptr<float>(), w);
      for (int64_t i = 0; i < b * t; ++i) al[i] += l.weight * (vr.dot(ConstRow(s + i * w, w)) + c0);
    }
    for (int64_t i = 0; i < b; ++i) masked_softmax(al + i * t, mask + i * t, t);
    // eq. 18: c = sum_p weight_p P_p (sum_t alpha_t s_pt) + b_p (alpha sums to 1).
    torch::autograd::variable_list pooled;
    torch::Tensor c;
    for (const auto& l : parts) {
      const int64_t w = in[l.states].size(2);
      torch::Tensor pool = torch::zeros({b, w});
      const float* s = in[l.states].data_ptr<float>();
      for (int64_t i = 0; i < b; ++i) {
        Row out(pool.data_ptr<float>() + i * w, w);
        for (int64_t j = 0; j < t; ++j)
          if (al[i * t + j] != 0.0f) out += al[i * t + j] * ConstRow(s + (i * t + j) * w, w);
      }
      torch::Tensor cp = l.project ? at::addmm(in[l.project + 1], pool, in[l.project].t()) : pool;
      if (l.weight != 1.0f) cp = cp * l.weight;
      c = c.defined() ? c + cp : cp;
      pooled.push_back(pool);
    }
    const bool dropout = in[kKeep].numel() > 0;
    const torch::Tensor cd = dropout ? c * in[kKeep] : c;
    const torch::Tensor beta = torch::softmax(at::addmm(in[kFeatureB], cd, in[kFeatureW].t()), -1);
    const torch::Tensor z = torch::cat({cd, static_cast<double>(f) * beta * in[kNewest]}, -1);
    const torch::Tensor a = torch::tanh(at::addmm(in[kHiddenB], z, in[kHiddenW].t()));
    const torch::Tensor out = at::addmm(in[kOutB], a, in[kOutW].t());
    torch::autograd::variable_list saved = in;
    saved.insert(saved.end(), {alpha, beta, cd, z, a});
    saved.insert(saved.end(), pooled.begin(), pooled.end());
    saved.insert(saved.end(), folded.begin(), folded.end());
    ctx->save_for_backward(saved);
    ctx->saved_data["inputs"] = static_cast<int64_t>(in.size());
    ctx->saved_data["has_project"] = has_project;
    ctx->saved_data["weights"] = weights;
    ctx->mark_non_differentiable({alpha, beta});
    return {out, alpha, beta};
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad_outputs);
};

// What HeadFunction::backward reads: the forward's inputs and saved tensors.
struct Saved {
  torch::autograd::variable_list in;  // the forward's inputs (Slot order)
  torch::Tensor alpha, beta, cd, z, a;
  std::vector<PartLayout> parts;
  std::vector<torch::Tensor> pooled, folded;  // per part: its pooled states, its folded score vector v_p
};

Saved unpack(torch::autograd::AutogradContext* ctx) {
  const auto saved = ctx->get_saved_variables();
  const auto n = static_cast<size_t>(ctx->saved_data["inputs"].toInt());
  Saved s;
  s.in.assign(saved.begin(), saved.begin() + static_cast<std::ptrdiff_t>(n));
  s.alpha = saved[n];
  s.beta = saved[n + 1];
  s.cd = saved[n + 2];
  s.z = saved[n + 3];
  s.a = saved[n + 4];
  s.parts = layout(ctx->saved_data["has_project"].toIntVector(), ctx->saved_data["weights"].toDoubleVector());
  for (size_t p = 0; p < s.parts.size(); ++p) {
    s.pooled.push_back(saved[n + 5 + p]);
    s.folded.push_back(saved[n + 5 + s.parts.size() + p]);
  }
  return s;
}

using NeedsGrad = std::function<bool(size_t)>;

// The MLP out = W_o tanh(W_h z + b_h) + b_o, z = [c, F beta newest], and the
// feature attention: the gradients of their weights and of newest into
// grads; returns dL/dc (after dropout's mask).
torch::Tensor mlp_backward(const Saved& s, const torch::Tensor& dout, const NeedsGrad& need,
                           torch::autograd::variable_list& grads) {
  const auto& in = s.in;
  const int64_t f = s.beta.size(1), h = s.cd.size(1);
  if (need(kOutW)) grads[kOutW] = at::mm(dout.t(), s.a);
  if (need(kOutB)) grads[kOutB] = dout.sum(0);
  const torch::Tensor du = at::mm(dout, in[kOutW]) * (1 - s.a * s.a);
  if (need(kHiddenW)) grads[kHiddenW] = at::mm(du.t(), s.z);
  if (need(kHiddenB)) grads[kHiddenB] = du.sum(0);
  const torch::Tensor dz = at::mm(du, in[kHiddenW]);
  const torch::Tensor dgate = dz.slice(1, h) * static_cast<double>(f);  // d(F beta newest) * F
  grads[kNewest] = dgate * s.beta;
  const torch::Tensor dbeta = dgate * in[kNewest];
  const torch::Tensor dlogit = s.beta * (dbeta - (dbeta * s.beta).sum(1, true));  // softmax backward
  if (need(kFeatureW)) grads[kFeatureW] = at::mm(dlogit.t(), s.cd);
  if (need(kFeatureB)) grads[kFeatureB] = dlogit.sum(0);
  torch::Tensor dc = dz.slice(1, 0, h) + at::mm(dlogit, in[kFeatureW]);
  if (in[kKeep].numel() > 0) dc = dc * in[kKeep];
  return dc;
}

// Through the context: dpooled_p = weight_p P_p^T dc per part (and the
// projections' gradients into grads).
std::vector<torch::Tensor> context_backward(const Saved& s, const torch::Tensor& dc, const NeedsGrad& need,
                                            torch::autograd::variable_list& grads) {
  std::vector<torch::Tensor> dpooled;
  for (size_t p = 0; p < s.parts.size(); ++p) {
    const auto& l = s.parts[p];
    const torch::Tensor dcp = l.weight != 1.0f ? dc * l.weight : dc;
    if (l.project) {
      if (need(l.project)) grads[l.project] = at::mm(dcp.t(), s.pooled[p]);
      if (need(l.project + 1)) grads[l.project + 1] = dcp.sum(0);
      dpooled.push_back(at::mm(dcp, s.in[l.project]).contiguous());
    } else {
      dpooled.push_back(dcp.contiguous());
    }
  }
  return dpooled;
}

// dalpha_t = sum_p dpooled_p . s_pt; returns dscore = alpha (dalpha - sum_t
// alpha dalpha) [B, T] and the sum of its entries into dscore_sum.
torch::Tensor score_backward(const Saved& s, const std::vector<torch::Tensor>& dpooled, float& dscore_sum) {
  const int64_t b = s.alpha.size(0), t = s.alpha.size(1);
  const float* al = s.alpha.data_ptr<float>();
  torch::Tensor dscore = torch::zeros({b, t});
  float* ds = dscore.data_ptr<float>();
  for (size_t p = 0; p < s.parts.size(); ++p) {
    const torch::Tensor& states = s.in[s.parts[p].states];
    const int64_t w = states.size(2);
    const float *st = states.data_ptr<float>(), *dp = dpooled[p].data_ptr<float>();
    for (int64_t i = 0; i < b; ++i)
      for (int64_t j = 0; j < t; ++j)
        if (al[i * t + j] != 0.0f) ds[i * t + j] += ConstRow(dp + i * w, w).dot(ConstRow(st + (i * t + j) * w, w));
  }
  dscore_sum = 0;
  for (int64_t i = 0; i < b; ++i) {
    float dot = 0;
    for (int64_t j = 0; j < t; ++j) dot += al[i * t + j] * ds[i * t + j];
    for (int64_t j = 0; j < t; ++j) {
      ds[i * t + j] = al[i * t + j] * (ds[i * t + j] - dot);
      dscore_sum += ds[i * t + j];
    }
  }
  return dscore;
}

// The states: ds_pt = alpha_t dpooled_p + weight_p dscore_t v_p; and v_p's
// own gradient, into the projections' and the score's.
void states_backward(const Saved& s, const std::vector<torch::Tensor>& dpooled, const torch::Tensor& dscore,
                     float dscore_sum, const NeedsGrad& need, torch::autograd::variable_list& grads) {
  const auto& in = s.in;
  const int64_t b = s.alpha.size(0), t = s.alpha.size(1);
  const float *al = s.alpha.data_ptr<float>(), *ds = dscore.data_ptr<float>();
  const torch::Tensor wa = in[kScoreW].reshape({-1});
  torch::Tensor dwa = torch::zeros_like(wa);
  for (size_t p = 0; p < s.parts.size(); ++p) {
    const auto& l = s.parts[p];
    const int64_t w = in[l.states].size(2);
    torch::Tensor dstates = torch::empty({b, t, w});
    torch::Tensor dv = torch::zeros({w});
    const bool want_dv = need(kScoreW) || (l.project && need(l.project));
    const float *st = in[l.states].data_ptr<float>(), *dp = dpooled[p].data_ptr<float>();
    float* dst = dstates.data_ptr<float>();
    const ConstRow vr(s.folded[p].data_ptr<float>(), w);
    Row dvr(dv.data_ptr<float>(), w);
    for (int64_t i = 0; i < b; ++i)
      for (int64_t j = 0; j < t; ++j) {
        const int64_t k = i * t + j;
        const float g = l.weight * ds[k];
        Row(dst + k * w, w) = al[k] * ConstRow(dp + i * w, w) + g * vr;
        if (want_dv && g != 0.0f) dvr += g * ConstRow(st + k * w, w);
      }
    grads[l.states] = dstates;
    const float dc0 = l.weight * dscore_sum;
    if (l.project) {
      // v = P^T w_a, c0 = w_a . b_P.
      if (need(l.project)) grads[l.project] += at::outer(wa, dv);
      if (need(l.project + 1)) grads[l.project + 1] += dc0 * wa;
      if (need(kScoreW)) dwa += at::mv(in[l.project], dv) + dc0 * in[l.project + 1];
    } else if (need(kScoreW)) {
      dwa += dv;
    }
  }
  if (need(kScoreW)) grads[kScoreW] = dwa.reshape_as(in[kScoreW]);
}

torch::autograd::variable_list HeadFunction::backward(torch::autograd::AutogradContext* ctx,
                                                      torch::autograd::variable_list grad_outputs) {
  const Saved s = unpack(ctx);
  const int64_t b = s.alpha.size(0);
  torch::autograd::variable_list grads(s.in.size());
  // Weight gradients only where asked for (saliency freezes the weights);
  // the inputs' gradients come from the same operations either way.
  const NeedsGrad need = [&](size_t k) { return ctx->needs_input_grad(k); };
  const torch::Tensor dout = grad_outputs[0].defined() ? grad_outputs[0].to(torch::kFloat).contiguous()
                                                       : torch::zeros({b, s.in[kOutW].size(0)});
  const torch::Tensor dc = mlp_backward(s, dout, need, grads);
  const std::vector<torch::Tensor> dpooled = context_backward(s, dc, need, grads);
  float dscore_sum = 0;
  const torch::Tensor dscore = score_backward(s, dpooled, dscore_sum);
  if (need(kScoreB)) grads[kScoreB] = torch::full({1}, dscore_sum);
  states_backward(s, dpooled, dscore, dscore_sum, need, grads);
  // One gradient per TensorList element, then none for the two vectors.
  torch::autograd::variable_list out(grads.begin(), grads.end());
  out[kMask] = torch::Tensor();
  out[kKeep] = torch::Tensor();
  out.push_back(torch::Tensor());
  out.push_back(torch::Tensor());
  return out;
}

}  // namespace

AttentionHeadImpl::Output head_training(AttentionHeadImpl& head, const std::vector<HeadTrainPart>& parts,
                                        const torch::Tensor& mask, const torch::Tensor& newest) {
  TORCH_CHECK(!parts.empty(), "head_training: no parts");
  const torch::nn::Linear &score = head.score(), &feature = head.feature(), &hidden = head.hidden(),
                          &out = head.out();
  const int64_t b = mask.size(0), h = score->weight.size(1);
  // The same draw as AttentionHeadImpl::forward: inverted dropout from the trainer's generator.
  const torch::Tensor keep =
      head.is_training() && head.dropout() > 0 ? head.dropout_keep(b, h) : torch::empty({0});
  std::vector<torch::Tensor> in{
      newest,        mask.to(torch::kFloat), keep,         score->weight, score->bias, feature->weight,
      feature->bias, hidden->weight,         hidden->bias, out->weight,   out->bias};
  std::vector<int64_t> has_project;
  std::vector<double> weights;
  for (const auto& p : parts) {
    in.push_back(p.states);
    if (p.project) {
      in.push_back((*p.project)->weight);
      in.push_back((*p.project)->bias);
    }
    has_project.push_back(p.project != nullptr);
    weights.push_back(p.weight);
  }
  const auto r = HeadFunction::apply(at::TensorList(in), has_project, weights);
  return {r[0], {r[1], r[2]}};
}

}  // namespace exac::models
