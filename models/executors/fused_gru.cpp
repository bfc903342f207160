#include "models/executors/fused_gru.hpp"

#include <ATen/Parallel.h>
#include <torch/autograd.h>
#include <torch/torch.h>

#include <array>
#include <cstring>
#include <memory>
#include <mutex>
#include <stdexcept>

#ifdef EXAC_HAVE_ONEDNN
#include <Eigen/Core>
#include <oneapi/dnnl/dnnl.h>  // dnnl_sgemm

#include "models/executors/packed_gru.hpp"
#endif

namespace exac::models {

#ifndef EXAC_HAVE_ONEDNN

bool onednn_available() { return false; }

struct GruWeightCache::Impl {};
GruWeightCache::GruWeightCache() : impl_(std::make_unique<Impl>()) {}
GruWeightCache::~GruWeightCache() = default;

torch::Tensor fused_window_gru(const torch::Tensor&, const std::vector<int64_t>&, const GruWeights&,
                                const GruWeights*, GruWeightCache*) {
  throw std::runtime_error("this exac was built without oneDNN (install libdnnl-dev and rebuild)");
}

torch::Tensor fused_carried_gru(const torch::Tensor&, const torch::Tensor&, const torch::Tensor&, int64_t,
                                const GruWeights&, GruWeightCache*) {
  throw std::runtime_error("this exac was built without oneDNN (install libdnnl-dev and rebuild)");
}

#else

bool onednn_available() { return true; }

namespace {

// Where position p of direction d's sequence reads row b of the window.
struct TimeMap {
  int64_t t;
  const std::vector<int64_t>& lengths;
  int64_t operator()(int direction, int64_t b, int64_t p) const {
    if (direction == 1) return t - 1 - p;  // newest first
    const int64_t shift = t - lengths[static_cast<size_t>(b)];
    return (p + shift) % t;  // real steps first
  }
};

torch::Tensor floats(std::initializer_list<int64_t> shape) { return torch::empty(shape, torch::kFloat); }

struct Dims {
  int64_t b, t, f, h;
};

Dims dims_of(const torch::Tensor& x, const GruWeights& w) {
  TORCH_CHECK(x.dim() == 3, "fused_window_gru: expected x [B, T, F], got ", x.sizes());
  return {x.size(0), x.size(1), x.size(2), w.weight_hh.size(1)};
}

// Direction dir's sequence [T, B, width] from a window tensor's rows
// [B, T, stride] (the `width` values from `offset` of each), and back (copied
// or added).
void to_sequence(const float* window, int64_t width, int64_t offset, int64_t stride, const TimeMap& map, int dir,
                 const Dims& d, float* seq) {
  for (int64_t b = 0; b < d.b; ++b)
    for (int64_t q = 0; q < d.t; ++q)
      std::memcpy(seq + (q * d.b + b) * width, window + (b * d.t + map(dir, b, q)) * stride + offset,
                  sizeof(float) * static_cast<size_t>(width));
}

void to_window(const float* seq, int64_t width, int64_t offset, int64_t stride, const TimeMap& map, int dir,
               const Dims& d, float* window, bool add) {
  for (int64_t b = 0; b < d.b; ++b)
    for (int64_t q = 0; q < d.t; ++q) {
      float* row = window + (b * d.t + map(dir, b, q)) * stride + offset;
      const float* from = seq + (q * d.b + b) * width;
      if (add)
        for (int64_t i = 0; i < width; ++i) row[i] += from[i];
      else
        std::memcpy(row, from, sizeof(float) * static_cast<size_t>(width));
    }
}

void check_weights(const GruWeights& w, const Dims& d) {
  auto check = [](const torch::Tensor& t, std::vector<int64_t> shape, const char* what) {
    TORCH_CHECK(t.defined() && t.sizes().vec() == shape && t.scalar_type() == torch::kFloat && t.is_contiguous() &&
                    t.device().is_cpu(),
                "fused_window_gru: ", what, " must be a contiguous CPU float tensor of shape ", shape,
                ", got ", t.defined() ? t.sizes().vec() : std::vector<int64_t>{});
  };
  check(w.weight_ih, {3 * d.h, d.f}, "weight_ih");
  check(w.weight_hh, {3 * d.h, d.h}, "weight_hh");
  check(w.bias_ih, {3 * d.h}, "bias_ih");
  check(w.bias_hh, {3 * d.h}, "bias_hh");
}

// The window's dimensions, after checking lengths and every direction's
// weights against them; applies LibTorch's thread count to this thread's
// OpenMP team, which the inference kernel and oneDNN's sgemm use.
Dims checked_dims(const torch::Tensor& x, const std::vector<int64_t>& lengths,
                  const std::vector<const GruWeights*>& dirs) {
  const Dims d = dims_of(x, *dirs[0]);
  TORCH_CHECK(static_cast<int64_t>(lengths.size()) == d.b, "fused_window_gru: ", lengths.size(),
              " lengths for a batch of ", d.b);
  for (const auto* w : dirs) check_weights(*w, d);
  at::internal::lazy_init_num_threads();
  return d;
}

std::shared_ptr<PackedGru> pack(const Dims& d, const GruWeights& w) {
  return std::make_shared<PackedGru>(w.weight_ih.data_ptr<float>(), w.weight_hh.data_ptr<float>(),
                                     w.bias_ih.data_ptr<float>(), w.bias_hh.data_ptr<float>(), d.f, d.h);
}

}  // namespace

struct GruWeightCache::Impl {
  std::mutex mutex;
  std::array<const void*, 4> storage{};
  std::array<int64_t, 4> versions{};
  std::shared_ptr<PackedGru> packed;

  std::shared_ptr<PackedGru> get(const Dims& d, const GruWeights& w) {
    const std::array<const torch::Tensor*, 4> ts{&w.weight_ih, &w.weight_hh, &w.bias_ih, &w.bias_hh};
    std::array<const void*, 4> now_storage{};
    std::array<int64_t, 4> now_versions{};
    for (size_t i = 0; i < ts.size(); ++i) {
      if (ts[i]->is_inference()) return pack(d, w);  // no version counter: never cached
      now_storage[i] = ts[i]->data_ptr();
      now_versions[i] = ts[i]->_version();
    }
    std::lock_guard<std::mutex> lock(mutex);
    if (!packed || now_storage != storage || now_versions != versions) {
      storage = now_storage;
      versions = now_versions;
      packed = pack(d, w);
    }
    return packed;
  }
};

GruWeightCache::GruWeightCache() : impl_(std::make_unique<Impl>()) {}
GruWeightCache::~GruWeightCache() = default;

namespace {

// With gradients (training, saliency) the GRU runs by hand: the forward on
// the inference kernel (PackedGru), which keeps each step's gates; the
// backward on oneDNN's sgemm (its JIT kernels) for the products and a plain
// loop for the gates. The backward computes the gradients autograd asks
// for: the input's for saliency (whose weights are frozen, and whose two
// backwards per forward, policy then value, share the saved gates), the
// weights' for training.
// oneDNN's own RNN backward always computed every gradient, with a scalar,
// strided loop for the bias and a repacking of the weights on every call;
// this one made a PPO update 19% faster (docs/gru_kernels.md, "The hand GRU").
using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
constexpr int64_t kHandRows = 128;  // rows per block (their gates for every step fit in the L2 cache)
constexpr int64_t kInferenceRows = 64;  // the fewest rows a thread of the inference GRU takes

// C = op(A) op(B) + beta C, row-major, by oneDNN's sgemm.
void sgemm(char ta, char tb, int64_t m, int64_t n, int64_t k, const float* a, int64_t lda, const float* b, int64_t ldb,
           float beta, float* c, int64_t ldc) {
  if (dnnl_sgemm(ta, tb, m, n, k, 1.0f, a, lda, b, ldb, beta, c, ldc) != dnnl_success)
    throw std::runtime_error("oneDNN's sgemm failed");
}

// The whole window GRU's inference: per direction, gather, run, scatter.
// Returns the output [B, T, D*H].
torch::Tensor window_inference(const torch::Tensor& x_in, const std::vector<int64_t>& lengths,
                               const std::vector<const GruWeights*>& dirs, GruWeightCache* caches) {
  const torch::Tensor x = x_in.contiguous();
  const Dims d = checked_dims(x, lengths, dirs);
  const int64_t nd = static_cast<int64_t>(dirs.size());
  torch::Tensor out = floats({d.b, d.t, nd * d.h});
  const TimeMap map{d.t, lengths};
  torch::Tensor src = floats({d.t, d.b, d.f}), dst = floats({d.t, d.b, d.h});
  for (int dir = 0; dir < nd; ++dir) {
    to_sequence(x.data_ptr<float>(), d.f, 0, d.f, map, dir, d, src.data_ptr<float>());
    const GruWeights& w = *dirs[static_cast<size_t>(dir)];
    const auto packed = caches ? caches[dir].impl().get(d, w) : pack(d, w);
    const float* sp = src.data_ptr<float>();
    float* dp = dst.data_ptr<float>();
    // Rows are independent sequences: threads take whole rows, every step.
    at::parallel_for(0, d.b, kInferenceRows, [&](int64_t begin, int64_t end) {
      packed->run(sp, d.t, d.b, begin, end - begin, dp);
    });
    to_window(dst.data_ptr<float>(), d.h, dir * d.h, nd * d.h, map, dir, d, out.data_ptr<float>(), false);
  }
  return out;
}


// One row of one step of hand_backward: from the gates (r, z, n, ghn), the
// output's gradient and the previous output, the gradients of the input
// gates (dgi) and of the hidden gates (dgh); carry goes in as the gradient
// from the later step and comes out as its direct part (z dh). Restrict
// pointers, so that the compiler vectorises the loop.
// The gates g are `units` apart (PackedGru::run's layout).
void hand_step_row(int64_t h, int64_t units, const float* __restrict g, const float* __restrict up,
                   const float* __restrict hp, float* __restrict carry, float* __restrict dgi, float* __restrict dgh) {
  for (int64_t u = 0; u < h; ++u) {
    const float r = g[u], z = g[units + u], n = g[2 * units + u], ghn = g[3 * units + u];
    const float dh = up[u] + carry[u];
    const float dan = dh * (1.0f - z) * (1.0f - n * n);
    const float dar = dan * ghn * r * (1.0f - r);
    const float daz = dh * (hp[u] - n) * z * (1.0f - z);
    dgi[u] = dar;
    dgh[u] = dar;
    dgi[h + u] = daz;
    dgh[h + u] = daz;
    dgi[2 * h + u] = dan;
    dgh[2 * h + u] = dan * r;
    carry[u] = dh * z;
  }
}

// One direction's gradients, accumulated (PyTorch's layout); null: not wanted.
struct HandGrads {
  float* src = nullptr;                   // [T, B, F], written
  float *weight_ih = nullptr, *weight_hh = nullptr, *bias_ih = nullptr, *bias_hh = nullptr;  // added to
};

// Carried memory's extras for hand_backward (fused_carried_gru): the state
// before step 0, the resets, the truncation, and where h0's gradient goes.
struct CarriedSteps {
  const float* h0 = nullptr;    // [B, H], or nullptr: zeros
  const float* keep = nullptr;  // [T, B]: 0 where the state was reset before that step
  int64_t bptt = 0;             // the state entering step t, t a positive multiple of bptt, was detached
  float* dh0 = nullptr;         // [B, H], written; nullptr: not wanted
};

// Rows [b0, b0 + nb) of the backward from the output's gradient ddst
// [T, B, H]: h_t = (1 - z) n + z h_{t-1} with n = tanh(gi_n + r ghn),
// r = sigmoid(gi_r + gh_r), z = sigmoid(gi_z + gh_z).
// gates: [T, B, 4 units], as PackedGru::run keeps them. carried: nullptr for
// a window (h_{-1} = 0, no resets).
void hand_backward(const GruWeights& w, const Dims& d, int64_t b0, int64_t nb, const float* src,
                   const float* dst, const float* gates, int64_t units, const float* ddst,
                   const HandGrads& out, const CarriedSteps* carried = nullptr) {
  const int64_t h = d.h;
  RowMatrix dgi(nb, 3 * h), dgh(nb, 3 * h), carry = RowMatrix::Zero(nb, h);
  const std::vector<float> zeros(static_cast<size_t>(h), 0.0f);  // h_{-1}
  RowMatrix started;  // carried: the states each step started from, reset rows zero
  if (carried) started.resize(nb, h);
  const auto kept = [&](int64_t t, int64_t i) {
    return !carried->keep || carried->keep[t * d.b + b0 + i] != 0.0f;
  };
  for (int64_t t = d.t - 1; t >= 0; --t) {
    const int64_t row = t * d.b + b0;
    const float* before = t > 0 ? dst + (row - d.b) * h : nullptr;  // [nb, H]: the step's starting states
    if (carried) {
      for (int64_t i = 0; i < nb; ++i) {
        const float* from = t > 0 ? before + i * h : carried->h0 ? carried->h0 + (b0 + i) * h : nullptr;
        if (from && kept(t, i))
          std::memcpy(started.row(i).data(), from, sizeof(float) * static_cast<size_t>(h));
        else
          started.row(i).setZero();
      }
      before = started.data();
    }
    for (int64_t i = 0; i < nb; ++i)
      hand_step_row(h, units, gates + (row + i) * 4 * units, ddst + (row + i) * h,
                    before ? before + i * h : zeros.data(), carry.row(i).data(), dgi.row(i).data(),
                    dgh.row(i).data());
    if (out.weight_ih)
      sgemm('T', 'N', 3 * h, d.f, nb, dgi.data(), 3 * h, src + row * d.f, d.f, 1.0f, out.weight_ih, d.f);
    if (out.weight_hh && before)
      sgemm('T', 'N', 3 * h, h, nb, dgh.data(), 3 * h, before, h, 1.0f, out.weight_hh, h);
    if (out.bias_ih) Eigen::Map<Eigen::RowVectorXf>(out.bias_ih, 3 * h) += dgi.colwise().sum();
    if (out.bias_hh) Eigen::Map<Eigen::RowVectorXf>(out.bias_hh, 3 * h) += dgh.colwise().sum();
    if (t > 0 || (carried && carried->dh0))
      sgemm('N', 'N', nb, h, 3 * h, dgh.data(), 3 * h, w.weight_hh.data_ptr<float>(), h, 1.0f, carry.data(), h);
    if (carried) {
      // Nothing flows into a state that was reset before step t, or across a truncation.
      if (t > 0 && carried->bptt > 0 && t % carried->bptt == 0) carry.setZero();
      for (int64_t i = 0; i < nb; ++i)
        if (!kept(t, i)) carry.row(i).setZero();
      if (t == 0 && carried->dh0)
        for (int64_t i = 0; i < nb; ++i)
          std::memcpy(carried->dh0 + (b0 + i) * h, carry.row(i).data(),
                      sizeof(float) * static_cast<size_t>(h));
    }
    if (out.src)
      sgemm('N', 'N', nb, d.f, 3 * h, dgi.data(), 3 * h, w.weight_ih.data_ptr<float>(), d.f, 0.0f,
            out.src + row * d.f, d.f);
  }
}

std::vector<GruWeights> contiguous_weights(const torch::autograd::variable_list& weights) {
  std::vector<GruWeights> w;
  for (size_t i = 0; i + 3 < weights.size(); i += 4)
    w.push_back({weights[i].contiguous(), weights[i + 1].contiguous(), weights[i + 2].contiguous(),
                 weights[i + 3].contiguous()});
  return w;
}

class HandGruFunction : public torch::autograd::Function<HandGruFunction> {
 public:
  // weights: 4 tensors per direction (weight_ih, weight_hh, bias_ih, bias_hh).
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const std::vector<int64_t>& lengths, at::TensorList weight_list) {
    // A TensorList (not a vector) so that apply() tracks every weight.
    const torch::autograd::variable_list weights(weight_list.begin(), weight_list.end());
    const torch::Tensor xc = x.contiguous();
    const std::vector<GruWeights> w = contiguous_weights(weights);
    const int64_t nd = static_cast<int64_t>(w.size());
    std::vector<const GruWeights*> dirs;
    for (const auto& wd : w) dirs.push_back(&wd);
    const Dims d = checked_dims(xc, lengths, dirs);
    const TimeMap map{d.t, lengths};
    torch::Tensor out = floats({d.b, d.t, nd * d.h});
    std::vector<torch::Tensor> saved;  // per direction: src, dst, gates
    for (int dir = 0; dir < nd; ++dir) {
      // The inference kernel, keeping every step's gates (weights packed per
      // call: they change with every optimiser step).
      const auto packed = pack(d, w[static_cast<size_t>(dir)]);
      torch::Tensor src = floats({d.t, d.b, d.f}), dst = floats({d.t, d.b, d.h});
      torch::Tensor gates = floats({d.t, d.b, 4 * packed->units()});
      to_sequence(xc.data_ptr<float>(), d.f, 0, d.f, map, dir, d, src.data_ptr<float>());
      for (int64_t b0 = 0; b0 < d.b; b0 += kHandRows)
        packed->run(src.data_ptr<float>(), d.t, d.b, b0, std::min(kHandRows, d.b - b0), dst.data_ptr<float>(),
                    gates.data_ptr<float>());
      to_window(dst.data_ptr<float>(), d.h, dir * d.h, nd * d.h, map, dir, d, out.data_ptr<float>(), false);
      saved.insert(saved.end(), {src, dst, gates});
    }
    ctx->save_for_backward(weights);
    ctx->saved_data["lengths"] = lengths;
    ctx->saved_data["buffers"] = saved;
    ctx->saved_data["input_size"] = d.f;
    return out;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad_outputs) {
    const std::vector<GruWeights> w = contiguous_weights(ctx->get_saved_variables());
    const auto lengths = ctx->saved_data["lengths"].toIntVector();
    const auto buffers = ctx->saved_data["buffers"].toTensorVector();
    const int64_t nd = static_cast<int64_t>(w.size());
    const torch::Tensor grad = grad_outputs[0].to(torch::kFloat).contiguous();
    const Dims d{grad.size(0), grad.size(1), ctx->saved_data["input_size"].toInt(), w[0].weight_hh.size(1)};
    at::internal::lazy_init_num_threads();
    const TimeMap map{d.t, lengths};
    // forward's inputs: x, lengths (no gradient), then the weights; undefined where not wanted.
    torch::autograd::variable_list out(2 + 4 * static_cast<size_t>(nd));
    const bool want_x = ctx->needs_input_grad(0);
    if (want_x) out[0] = torch::zeros({d.b, d.t, d.f}, torch::kFloat);
    torch::Tensor ddst = floats({d.t, d.b, d.h}), dsrc = floats({d.t, d.b, d.f});
    for (int dir = 0; dir < nd; ++dir) {
      to_sequence(grad.data_ptr<float>(), d.h, dir * d.h, nd * d.h, map, dir, d, ddst.data_ptr<float>());
      const int64_t shapes[4][2] = {{3 * d.h, d.f}, {3 * d.h, d.h}, {3 * d.h, 1}, {3 * d.h, 1}};
      float* grads[4] = {nullptr, nullptr, nullptr, nullptr};
      for (int k = 0; k < 4; ++k) {
        // needs_input_grad counts the tensors only (x, then the weights); out holds lengths' slot too.
        const size_t at = 2 + 4 * static_cast<size_t>(dir) + k;
        if (!ctx->needs_input_grad(at - 1)) continue;
        out[at] = torch::zeros(k < 2 ? std::vector<int64_t>{shapes[k][0], shapes[k][1]}
                                     : std::vector<int64_t>{shapes[k][0]},
                               torch::kFloat);
        grads[k] = out[at].data_ptr<float>();
      }
      const HandGrads g{want_x ? dsrc.data_ptr<float>() : nullptr, grads[0], grads[1], grads[2], grads[3]};
      const auto* saved = &buffers[3 * static_cast<size_t>(dir)];
      for (int64_t b0 = 0; b0 < d.b; b0 += kHandRows)
        hand_backward(w[static_cast<size_t>(dir)], d, b0, std::min(kHandRows, d.b - b0), saved[0].data_ptr<float>(),
                      saved[1].data_ptr<float>(), saved[2].data_ptr<float>(), saved[2].size(2) / 4,
                      ddst.data_ptr<float>(), g);
      if (want_x) to_window(dsrc.data_ptr<float>(), d.f, 0, d.f, map, dir, d, out[0].data_ptr<float>(), true);
    }
    return out;
  }
};

// A segment's dimensions (x [L, B, F] time-major) after checking w against them; applies
// LibTorch's thread count to this thread's OpenMP team, as checked_dims.
Dims carried_dims(const torch::Tensor& x, const GruWeights& w) {
  const Dims d{x.size(1), x.size(0), x.size(2), w.weight_hh.size(1)};
  check_weights(w, d);
  at::internal::lazy_init_num_threads();
  return d;
}

// Carried memory's GRU over a segment, by hand as HandGruFunction: forward on the inference kernel
// from h0 with the resets, keeping the gates; backward through them with the truncation.
class CarriedGruFunction : public torch::autograd::Function<CarriedGruFunction> {
 public:
  // x [L, B, F], h0 [B, H], keep [L, B]; weights: weight_ih, weight_hh, bias_ih, bias_hh.
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& h0, const torch::Tensor& keep, int64_t bptt,
                               at::TensorList weight_list) {
    const torch::autograd::variable_list weights(weight_list.begin(), weight_list.end());
    const GruWeights w = contiguous_weights(weights)[0];
    const torch::Tensor xc = x.contiguous(), hc = h0.contiguous(), kc = keep.contiguous();
    const Dims d = carried_dims(x, w);
    const auto packed = pack(d, w);
    torch::Tensor dst = floats({d.t, d.b, d.h}), gates = floats({d.t, d.b, 4 * packed->units()});
    for (int64_t b0 = 0; b0 < d.b; b0 += kHandRows)
      packed->run(xc.data_ptr<float>(), d.t, d.b, b0, std::min(kHandRows, d.b - b0), dst.data_ptr<float>(),
                  gates.data_ptr<float>(), hc.data_ptr<float>(), kc.data_ptr<float>());
    // dst is the output: saved by save_for_backward, which holds an output without the reference
    // cycle (output -> node -> output) that saved_data would make, and leak.
    torch::autograd::variable_list saved = weights;
    saved.push_back(dst);
    ctx->save_for_backward(saved);
    ctx->saved_data["buffers"] = std::vector<torch::Tensor>{xc, gates, hc, kc};
    ctx->saved_data["bptt"] = bptt;
    return dst;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad_outputs) {
    const torch::autograd::variable_list saved = ctx->get_saved_variables();  // the weights, the output
    const GruWeights w = contiguous_weights(saved)[0];
    const torch::Tensor& dst = saved[4];
    const auto buffers = ctx->saved_data["buffers"].toTensorVector();  // x, gates, h0, keep
    const torch::Tensor& x = buffers[0];
    const torch::Tensor grad = grad_outputs[0].to(torch::kFloat).contiguous();
    const Dims d{x.size(1), x.size(0), x.size(2), w.weight_hh.size(1)};
    at::internal::lazy_init_num_threads();
    // forward's arguments: x, h0, keep, bptt, then the weights; needs_input_grad counts tensors only
    // (x 0, h0 1, keep 2, the weights 3..6).
    torch::autograd::variable_list out(8);
    if (ctx->needs_input_grad(0)) out[0] = floats({d.t, d.b, d.f});
    if (ctx->needs_input_grad(1)) out[1] = floats({d.b, d.h});
    const std::vector<int64_t> shapes[4] = {{3 * d.h, d.f}, {3 * d.h, d.h}, {3 * d.h}, {3 * d.h}};
    float* grads[4] = {nullptr, nullptr, nullptr, nullptr};
    for (int k = 0; k < 4; ++k) {
      if (!ctx->needs_input_grad(3 + static_cast<size_t>(k))) continue;
      out[4 + static_cast<size_t>(k)] = torch::zeros(shapes[k], torch::kFloat);
      grads[k] = out[4 + static_cast<size_t>(k)].data_ptr<float>();
    }
    const HandGrads g{out[0].defined() ? out[0].data_ptr<float>() : nullptr, grads[0], grads[1], grads[2],
                      grads[3]};
    const CarriedSteps carried{buffers[2].data_ptr<float>(), buffers[3].data_ptr<float>(),
                               ctx->saved_data["bptt"].toInt(),
                               out[1].defined() ? out[1].data_ptr<float>() : nullptr};
    for (int64_t b0 = 0; b0 < d.b; b0 += kHandRows)
      hand_backward(w, d, b0, std::min(kHandRows, d.b - b0), x.data_ptr<float>(), dst.data_ptr<float>(),
                    buffers[1].data_ptr<float>(), buffers[1].size(2) / 4, grad.data_ptr<float>(), g,
                    &carried);
    return out;
  }
};

}  // namespace

torch::Tensor fused_carried_gru(const torch::Tensor& x, const torch::Tensor& h0, const torch::Tensor& keep,
                                int64_t bptt, const GruWeights& w, GruWeightCache* cache) {
  TORCH_CHECK(x.device().is_cpu(), "fused_carried_gru: it runs on the CPU, got a tensor on ", x.device());
  TORCH_CHECK(h0.size(1) == w.weight_hh.size(1), "fused_carried_gru: expected h0 [B, ", w.weight_hh.size(1),
              "], got ", h0.sizes());
  TORCH_CHECK(
      x.dim() == 3 && h0.dim() == 2 && h0.size(0) == x.size(1) &&
          (!keep.defined() || (keep.dim() == 2 && keep.size(0) == x.size(0) && keep.size(1) == x.size(1))),
      "fused_carried_gru: expected x [L, B, F], h0 [B, H] and keep [L, B], got ", x.sizes(), ", ", h0.sizes(),
      " and ", keep.sizes());
  TORCH_CHECK(bptt >= 1, "fused_carried_gru: bptt must be >= 1, got ", bptt);
  const torch::Tensor xf = x.to(torch::kFloat), hf = h0.to(torch::kFloat);
  const torch::autograd::variable_list weights{w.weight_ih, w.weight_hh, w.bias_ih, w.bias_hh};
  bool needs_grad = xf.requires_grad() || hf.requires_grad();
  for (const auto& t : weights) needs_grad = needs_grad || t.requires_grad();
  if (torch::GradMode::is_enabled() && needs_grad)
    return CarriedGruFunction::apply(
        xf, hf, keep.defined() ? keep.to(torch::kFloat) : torch::ones({x.size(0), x.size(1)}), bptt,
        at::TensorList(weights));
  const torch::Tensor xc = xf.contiguous(), hc = hf.contiguous();
  const torch::Tensor kc = keep.defined() ? keep.to(torch::kFloat).contiguous() : torch::Tensor();
  const Dims d = carried_dims(x, w);
  const auto packed = cache ? cache->impl().get(d, w) : pack(d, w);
  torch::Tensor dst = floats({d.t, d.b, d.h});
  at::parallel_for(0, d.b, kInferenceRows, [&](int64_t begin, int64_t end) {
    packed->run(xc.data_ptr<float>(), d.t, d.b, begin, end - begin, dst.data_ptr<float>(), nullptr,
                hc.data_ptr<float>(), kc.defined() ? kc.data_ptr<float>() : nullptr);
  });
  return dst;
}

torch::Tensor fused_window_gru(const torch::Tensor& x, const std::vector<int64_t>& lengths,
                                const GruWeights& forward, const GruWeights* backward, GruWeightCache* caches) {
  TORCH_CHECK(x.device().is_cpu(), "fused_window_gru: oneDNN runs on the CPU, got a tensor on ", x.device());
  const torch::Tensor xf = x.to(torch::kFloat);
  torch::autograd::variable_list weights{forward.weight_ih, forward.weight_hh, forward.bias_ih, forward.bias_hh};
  if (backward)
    weights.insert(weights.end(), {backward->weight_ih, backward->weight_hh, backward->bias_ih, backward->bias_hh});
  bool needs_grad = xf.requires_grad();
  for (const auto& w : weights) needs_grad = needs_grad || w.requires_grad();
  if (torch::GradMode::is_enabled() && needs_grad) return HandGruFunction::apply(xf, lengths, at::TensorList(weights));
  std::vector<const GruWeights*> dirs{&forward};
  if (backward) dirs.push_back(backward);
  return window_inference(xf, lengths, dirs, caches);
}

#endif  // EXAC_HAVE_ONEDNN

FusedGru::FusedGru() {
  if (!onednn_available())
    throw std::invalid_argument("model.gru_backend = fused: this exac was built without oneDNN");
}

namespace {
GruWeights weights_of(torch::nn::GRU& gru) {
  const auto w = gru->all_weights();  // weight_ih, weight_hh, bias_ih, bias_hh
  return GruWeights{w[0], w[1], w[2], w[3]};
}
}  // namespace

torch::Tensor FusedGru::carried(const torch::Tensor& x, const torch::Tensor& h0, const torch::Tensor& keep,
                                int64_t bptt, torch::nn::GRU& gru, int direction) {
  return fused_carried_gru(x, h0, keep, bptt, weights_of(gru), &caches_[direction == 0 ? 0 : 1]);
}

void FusedGru::step_host(const float* x, const float* h0, int64_t rows, float* dst, torch::nn::GRU& gru) {
#ifdef EXAC_HAVE_ONEDNN
  const GruWeights w = weights_of(gru);
  const Dims d{rows, 1, w.weight_ih.size(1), w.weight_hh.size(1)};
  const auto packed = caches_[0].impl().get(d, w);
  at::parallel_for(0, rows, kInferenceRows, [&](int64_t begin, int64_t end) {
    packed->run(x, 1, rows, begin, end - begin, dst, nullptr, h0, nullptr);
  });
#else
  (void)x, (void)h0, (void)rows, (void)dst, (void)gru;
  throw std::runtime_error("this exac was built without oneDNN (install libdnnl-dev and rebuild)");
#endif
}

torch::Tensor FusedGru::forward(const torch::Tensor& x, const torch::Tensor& mask, torch::nn::GRU& forward,
                                torch::nn::GRU* backward) {
  // Real steps per row (the mask is 1 on them, padding at the front).
  const torch::Tensor m = mask.to(torch::kFloat).contiguous();
  const float* mp = m.data_ptr<float>();
  const int64_t b = x.size(0), t = x.size(1);
  std::vector<int64_t> lengths(static_cast<size_t>(b));
  for (int64_t i = 0; i < b; ++i) {
    int64_t n = 0;
    for (int64_t j = 0; j < t; ++j) n += mp[i * t + j] > 0.5f;
    lengths[static_cast<size_t>(i)] = n;
  }
  const GruWeights f = weights_of(forward);
  if (!backward) return fused_window_gru(x, lengths, f, nullptr, caches_);
  const GruWeights bw = weights_of(*backward);
  return fused_window_gru(x, lengths, f, &bw, caches_);
}

}  // namespace exac::models
