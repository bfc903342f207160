// The attention heads' inference executor (fused_heads.hpp): plain loops
// and Eigen instead of a few dozen small LibTorch ops (acting;
// docs/gru_kernels.md).
#include <torch/torch.h>

#include <Eigen/Core>

#include "models/executors/fused_heads.hpp"
#include "models/executors/kernels.hpp"
#include "models/executors/linear_map.hpp"

namespace exac::models {

AttentionHeadImpl::Output head_inference(const AttentionHeadImpl& head, const std::vector<HeadPart>& parts,
                                         int64_t b, int64_t t, const float* mask, const float* window) {
  const torch::nn::Linear &score_layer = head.score(), &feature_layer = head.feature(),
                          &hidden_layer = head.hidden(), &out_layer = head.out();
  const int64_t w = score_layer->weight.size(1), f = head.features();
  const Eigen::Map<const Eigen::VectorXf> score_w(score_layer->weight.data_ptr<float>(), w);
  torch::Tensor alpha = torch::empty({b, t}), beta = torch::empty({b, f});
  MutableMap a(alpha.data_ptr<float>(), b * t, 1);
  a.setConstant(score_layer->bias.data_ptr<float>()[0]);
  // eq. 17: scores w_a . h_t + b_a, part by part.
  for (const auto& p : parts) {
    const ConstMap states(p.states, b * t, p.width);
    if (p.project) {
      const auto& l = *p.project;
      const ConstMap pw(l->weight.data_ptr<float>(), w, p.width);
      const Eigen::Map<const Eigen::VectorXf> pb(l->bias.data_ptr<float>(), w);
      const Eigen::VectorXf folded = pw.transpose() * score_w;
      a.noalias() += p.weight * (states * folded);
      a.array() += p.weight * pb.dot(score_w);
    } else {
      a.noalias() += p.weight * (states * score_w);
    }
  }
  for (int64_t i = 0; i < b; ++i) masked_softmax(alpha.data_ptr<float>() + i * t, mask + i * t, t);
  // eq. 18: c = sum_t alpha_t h_t, part by part.
  RowMatrix c = RowMatrix::Zero(b, w);
  for (const auto& p : parts) {
    const ConstMap states(p.states, b * t, p.width);
    RowMatrix pooled(b, p.width);
    for (int64_t i = 0; i < b; ++i)
      pooled.row(i).noalias() = a.block(i * t, 0, t, 1).transpose() * states.block(i * t, 0, t, p.width);
    if (p.project) {
      RowMatrix projected(b, w);
      linear(ConstMap(pooled.data(), b, p.width), *p.project, MutableMap(projected.data(), b, w));
      c += p.weight * projected;
    } else {
      c += p.weight * pooled;
    }
  }
  MutableMap bt(beta.data_ptr<float>(), b, f);
  linear(ConstMap(c.data(), b, w), feature_layer, bt);
  RowMatrix z(b, w + f);
  z.leftCols(w) = c;
  for (int64_t i = 0; i < b; ++i) {
    masked_softmax(beta.data_ptr<float>() + i * f, nullptr, f);
    const float* newest = window + (i * t + t - 1) * f;
    for (int64_t j = 0; j < f; ++j) z(i, w + j) = static_cast<float>(f) * bt(i, j) * newest[j];
  }
  RowMatrix hidden(b, hidden_layer->weight.size(0));
  linear(ConstMap(z.data(), b, w + f), hidden_layer, MutableMap(hidden.data(), hidden.rows(), hidden.cols()));
  hidden = hidden.array().tanh().matrix();
  torch::Tensor out = torch::empty({b, out_layer->weight.size(0)});
  linear(ConstMap(hidden.data(), hidden.rows(), hidden.cols()), out_layer,
         MutableMap(out.data_ptr<float>(), b, out.size(1)));
  return {out, {alpha, beta}};
}

void head_step_inference(const AttentionHeadImpl& head, const float* h, int64_t b, int64_t width,
                         const float* newest, float* out) {
  const torch::nn::Linear &feature_layer = head.feature(), &hidden_layer = head.hidden(),
                          &out_layer = head.out();
  const int64_t f = head.features(), units = hidden_layer->weight.size(0);
  thread_local RowMatrix beta, z, hidden;
  beta.resize(b, f);
  z.resize(b, width + f);
  hidden.resize(b, units);
  // As head_inference with t = 1: alpha = 1, c = 1 * h.
  const ConstMap c(h, b, width);
  linear(c, feature_layer, MutableMap(beta.data(), b, f));
  z.leftCols(width) = c;
  for (int64_t i = 0; i < b; ++i) {
    masked_softmax(beta.data() + i * f, nullptr, f);
    for (int64_t j = 0; j < f; ++j) z(i, width + j) = static_cast<float>(f) * beta(i, j) * newest[i * f + j];
  }
  linear(ConstMap(z.data(), b, width + f), hidden_layer, MutableMap(hidden.data(), b, units));
  hidden = hidden.array().tanh().matrix();
  linear(ConstMap(hidden.data(), b, units), out_layer, MutableMap(out, b, out_layer->weight.size(0)));
}

}  // namespace exac::models
