#include "models/onednn_gru.hpp"

#include <ATen/Parallel.h>
#include <torch/autograd.h>
#include <torch/torch.h>

#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <tuple>

#ifdef EXAC_HAVE_ONEDNN
#include <Eigen/Core>
#include <oneapi/dnnl/dnnl.hpp>
#endif

namespace exac::models {

#ifndef EXAC_HAVE_ONEDNN

bool onednn_available() { return false; }

struct GruWeightCache::Impl {};
GruWeightCache::GruWeightCache() : impl_(std::make_unique<Impl>()) {}
GruWeightCache::~GruWeightCache() = default;

torch::Tensor onednn_window_gru(const torch::Tensor&, const std::vector<int64_t>&, const GruWeights&,
                                const GruWeights*, GruWeightCache*) {
  throw std::runtime_error("this exac was built without oneDNN (install libdnnl-dev and rebuild)");
}

#else

bool onednn_available() { return true; }

namespace {

using dnnl::memory;
using Tag = memory::format_tag;
constexpr auto kF32 = memory::data_type::f32;

// oneDNN's gate g is PyTorch's gate kTorchGate[g]: (u, r, o) = (z, r, n).
constexpr int64_t kTorchGate[3] = {1, 0, 2};

dnnl::engine& engine() {
  static dnnl::engine e(dnnl::engine::kind::cpu, 0);
  return e;
}

dnnl::stream& stream() {
  thread_local dnnl::stream s(engine());
  return s;
}

// 64-byte aligned bytes that are never zeroed (oneDNN writes before reading).
struct Buffer {
  explicit Buffer(size_t n) : size(n) {
    if (posix_memalign(&data, 64, n > 0 ? n : 64) != 0) throw std::bad_alloc();
  }
  ~Buffer() { std::free(data); }
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  void* data = nullptr;
  size_t size;
};

// Training workspaces live from a forward to its backward and are large
// (about 77 KB per sample and direction): fresh ones would go through mmap
// and page faults on every minibatch (docs/gru_kernels.md), so they are
// pooled. A workspace is a uint8 tensor whose deleter returns its buffer.
class WorkspacePool {
 public:
  torch::Tensor take(size_t bytes) {
    std::unique_ptr<Buffer> buffer;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto it = free_.begin(); it != free_.end(); ++it)
        if ((*it)->size >= bytes) {
          buffer = std::move(*it);
          free_.erase(it);
          break;
        }
    }
    if (!buffer) buffer = std::make_unique<Buffer>(bytes);
    Buffer* raw = buffer.release();
    return torch::from_blob(
        raw->data, {static_cast<int64_t>(bytes)}, [this, raw](void*) { give(raw); },
        torch::TensorOptions().dtype(torch::kUInt8));
  }

 private:
  static constexpr size_t kKeep = 16;  // buffers kept for reuse (a minibatch needs one per direction)
  void give(Buffer* raw) {
    std::unique_ptr<Buffer> buffer(raw);
    std::lock_guard<std::mutex> lock(mutex_);
    if (free_.size() < kKeep) free_.push_back(std::move(buffer));
  }
  std::mutex mutex_;
  std::vector<std::unique_ptr<Buffer>> free_;
};

WorkspacePool& workspaces() {
  static auto* pool = new WorkspacePool;  // never destroyed: tensors may outlive static destruction
  return *pool;
}

// The scratchpad is the caller's (scratchpad_mode::user), one per thread, so
// that primitives shared by every thread may run concurrently.
void* scratchpad(size_t bytes) {
  thread_local std::unique_ptr<Buffer> buffer;
  if (!buffer || buffer->size < bytes) buffer = std::make_unique<Buffer>(bytes);
  return buffer->data;
}

struct Key {
  int64_t t, n, f, h;
  bool training;
  bool operator<(const Key& o) const {
    return std::tie(t, n, f, h, training) < std::tie(o.t, o.n, o.f, o.h, o.training);
  }
};

// One direction's primitives for one shape. Both directions share them: the
// backward direction is the forward primitive run on the reversed window.
struct Primitives {
  dnnl::lbr_gru_forward::primitive_desc forward_pd;
  dnnl::lbr_gru_forward forward;
  dnnl::lbr_gru_backward::primitive_desc backward_pd;  // training only
  dnnl::lbr_gru_backward backward;
};

const Primitives& primitives(const Key& k) {
  // Creating a primitive costs milliseconds: one per shape, kept for the process.
  static std::mutex mutex;
  static auto* cache = new std::map<Key, std::unique_ptr<Primitives>>;
  std::lock_guard<std::mutex> lock(mutex);
  auto& slot = (*cache)[k];
  if (slot) return *slot;
  const memory::desc src({k.t, k.n, k.f}, kF32, Tag::tnc);
  const memory::desc dst({k.t, k.n, k.h}, kF32, Tag::tnc);
  const memory::desc none;  // zero initial state, no final state
  const memory::desc w_layer({1, 1, k.f, 3, k.h}, kF32, Tag::ldigo);
  const memory::desc w_iter({1, 1, k.h, 3, k.h}, kF32, Tag::ldigo);
  const memory::desc bias({1, 1, 4, k.h}, kF32, Tag::ldgo);
  dnnl::primitive_attr attr;
  attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
  auto p = std::make_unique<Primitives>();
  const auto prop = k.training ? dnnl::prop_kind::forward_training : dnnl::prop_kind::forward_inference;
  // Inference lets oneDNN choose its weights layout (packed GEMM weights,
  // made once per parameter version by GruWeightCache); training keeps
  // ldigo, which the backward pass shares.
  const memory::desc w_layer_any({1, 1, k.f, 3, k.h}, kF32, Tag::any);
  const memory::desc w_iter_any({1, 1, k.h, 3, k.h}, kF32, Tag::any);
  const dnnl::lbr_gru_forward::desc fd(prop, dnnl::rnn_direction::unidirectional_left2right, src, none,
                                       k.training ? w_layer : w_layer_any, k.training ? w_iter : w_iter_any,
                                       bias, dst, none);
  p->forward_pd = dnnl::lbr_gru_forward::primitive_desc(fd, attr, engine());
  p->forward = dnnl::lbr_gru_forward(p->forward_pd);
  if (k.training) {
    const memory::desc bw_layer({1, 1, k.f, 3, k.h}, kF32, Tag::ldgoi);
    const memory::desc bw_iter({1, 1, k.h, 3, k.h}, kF32, Tag::ldgoi);
    const dnnl::lbr_gru_backward::desc bd(dnnl::prop_kind::backward, dnnl::rnn_direction::unidirectional_left2right,
                                          src, none, bw_layer, bw_iter, bias, dst, none, src, none, w_layer,
                                          w_iter, bias, dst, none);
    p->backward_pd = dnnl::lbr_gru_backward::primitive_desc(bd, attr, engine(), p->forward_pd);
    p->backward = dnnl::lbr_gru_backward(p->backward_pd);
  }
  slot = std::move(p);
  return *slot;
}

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

// PyTorch [3H, in] (gates r, z, n) -> oneDNN ldigo [in][3][H] (gates u, r, o).
void pack_ldigo(const torch::Tensor& w, int64_t in, int64_t h, float* out) {
  const float* src = w.data_ptr<float>();
  for (int64_t g = 0; g < 3; ++g)
    for (int64_t o = 0; o < h; ++o) {
      const float* row = src + (kTorchGate[g] * h + o) * in;
      for (int64_t i = 0; i < in; ++i) out[(i * 3 + g) * h + o] = row[i];
    }
}

// PyTorch [3H, in] -> oneDNN ldgoi [3][H][in]: PyTorch's own layout, gates reordered.
void pack_ldgoi(const torch::Tensor& w, int64_t in, int64_t h, float* out) {
  const float* src = w.data_ptr<float>();
  for (int64_t g = 0; g < 3; ++g)
    std::memcpy(out + g * h * in, src + kTorchGate[g] * h * in, sizeof(float) * static_cast<size_t>(h * in));
}

// lbr_gru's 4 bias rows: b_u and b_r summed over input and hidden, b_in, b_hn.
void pack_bias(const GruWeights& w, int64_t h, float* out) {
  const float* bi = w.bias_ih.data_ptr<float>();
  const float* bh = w.bias_hh.data_ptr<float>();
  for (int64_t o = 0; o < h; ++o) {
    out[o] = bi[h + o] + bh[h + o];            // u = z
    out[h + o] = bi[o] + bh[o];                // r
    out[2 * h + o] = bi[2 * h + o];            // o: input part
    out[3 * h + o] = bh[2 * h + o];            // o: hidden part, inside r * (.)
  }
}

// oneDNN ldigo [in][3][H] -> PyTorch [3H, in].
void unpack_ldigo(const float* in_ptr, int64_t in, int64_t h, torch::Tensor& out) {
  float* dst = out.data_ptr<float>();
  for (int64_t g = 0; g < 3; ++g)
    for (int64_t o = 0; o < h; ++o) {
      float* row = dst + (kTorchGate[g] * h + o) * in;
      for (int64_t i = 0; i < in; ++i) row[i] = in_ptr[(i * 3 + g) * h + o];
    }
}

torch::Tensor floats(std::initializer_list<int64_t> shape) { return torch::empty(shape, torch::kFloat); }

struct Dims {
  int64_t b, t, f, h;
};

Dims dims_of(const torch::Tensor& x, const GruWeights& w) {
  TORCH_CHECK(x.dim() == 3, "onednn_window_gru: expected x [B, T, F], got ", x.sizes());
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
                "onednn_window_gru: ", what, " must be a contiguous CPU float tensor of shape ", shape,
                ", got ", t.defined() ? t.sizes().vec() : std::vector<int64_t>{});
  };
  check(w.weight_ih, {3 * d.h, d.f}, "weight_ih");
  check(w.weight_hh, {3 * d.h, d.h}, "weight_hh");
  check(w.bias_ih, {3 * d.h}, "bias_ih");
  check(w.bias_hh, {3 * d.h}, "bias_hh");
}

// One direction's weights in the layouts a forward primitive wants.
struct PackedWeights {
  memory w_layer, w_iter;
  std::vector<float> bias;
};

std::shared_ptr<PackedWeights> pack(const Primitives& p, const Dims& d, const GruWeights& w) {
  auto packed = std::make_shared<PackedWeights>();
  const auto& pd = p.forward_pd;
  auto to_layout = [&](const torch::Tensor& t, int64_t in, const memory::desc& want) {
    const memory::desc plain({1, 1, in, 3, d.h}, kF32, Tag::ldigo);
    memory user(plain, engine());
    pack_ldigo(t, in, d.h, static_cast<float*>(user.get_data_handle()));
    if (want == plain) return user;
    memory out(want, engine());
    dnnl::reorder(user, out).execute(stream(), user, out);
    stream().wait();
    return out;
  };
  packed->w_layer = to_layout(w.weight_ih, d.f, pd.weights_layer_desc());
  packed->w_iter = to_layout(w.weight_hh, d.h, pd.weights_iter_desc());
  packed->bias.resize(static_cast<size_t>(4 * d.h));
  pack_bias(w, d.h, packed->bias.data());
  return packed;
}

}  // namespace

struct GruWeightCache::Impl {
  std::mutex mutex;
  std::vector<const void*> storage;
  std::vector<int64_t> versions;
  std::map<int64_t, std::shared_ptr<PackedWeights>> by_batch;  // the inference layout may depend on B

  std::shared_ptr<PackedWeights> get(const Primitives& p, const Dims& d, const GruWeights& w) {
    const std::vector<const torch::Tensor*> ts{&w.weight_ih, &w.weight_hh, &w.bias_ih, &w.bias_hh};
    std::vector<const void*> now_storage;
    std::vector<int64_t> now_versions;
    for (const auto* t : ts) {
      if (t->is_inference()) return pack(p, d, w);  // no version counter: never cached
      now_storage.push_back(t->data_ptr());
      now_versions.push_back(t->_version());
    }
    std::lock_guard<std::mutex> lock(mutex);
    if (now_storage != storage || now_versions != versions) {
      storage = now_storage;
      versions = now_versions;
      by_batch.clear();
    }
    auto& slot = by_batch[d.b];
    if (!slot) slot = pack(p, d, w);
    return slot;
  }
};

GruWeightCache::GruWeightCache() : impl_(std::make_unique<Impl>()) {}
GruWeightCache::~GruWeightCache() = default;

namespace {

// Runs one direction forward; fills dst [T, B, H] from src [T, B, F].
void run_forward(const Primitives& p, const PackedWeights& w, float* src, float* dst, void* workspace) {
  const auto& pd = p.forward_pd;
  std::unordered_map<int, memory> args{
      {DNNL_ARG_SRC_LAYER, memory(pd.src_layer_desc(), engine(), src)},
      {DNNL_ARG_WEIGHTS_LAYER, w.w_layer},
      {DNNL_ARG_WEIGHTS_ITER, w.w_iter},
      {DNNL_ARG_BIAS, memory(pd.bias_desc(), engine(), const_cast<float*>(w.bias.data()))},
      {DNNL_ARG_DST_LAYER, memory(pd.dst_layer_desc(), engine(), dst)},
      {DNNL_ARG_SCRATCHPAD, memory(pd.scratchpad_desc(), engine(), scratchpad(pd.scratchpad_desc().get_size()))}};
  if (workspace) args.emplace(DNNL_ARG_WORKSPACE, memory(pd.workspace_desc(), engine(), workspace));
  p.forward.execute(stream(), args);
  stream().wait();
}

// The whole window GRU forward: per direction, gather, run, scatter.
// Returns the output [B, T, D*H] and, for training, each direction's src,
// dst and workspace (what its backward needs).
struct ForwardResult {
  torch::Tensor out;
  std::vector<torch::Tensor> saved;  // per direction: src, dst, workspace
};

ForwardResult window_forward(const torch::Tensor& x_in, const std::vector<int64_t>& lengths,
                             const std::vector<const GruWeights*>& dirs, bool training,
                             GruWeightCache* caches) {
  const torch::Tensor x = x_in.contiguous();
  const Dims d = dims_of(x, *dirs[0]);
  TORCH_CHECK(static_cast<int64_t>(lengths.size()) == d.b, "onednn_window_gru: ", lengths.size(),
              " lengths for a batch of ", d.b);
  for (const auto* w : dirs) check_weights(*w, d);
  at::internal::lazy_init_num_threads();  // this thread's OpenMP team follows at::set_num_threads
  const Primitives& p = primitives({d.t, d.b, d.f, d.h, training});
  const int64_t nd = static_cast<int64_t>(dirs.size());
  ForwardResult r;
  r.out = floats({d.b, d.t, nd * d.h});
  const TimeMap map{d.t, lengths};
  const float* xs = x.data_ptr<float>();
  float* out = r.out.data_ptr<float>();
  for (int dir = 0; dir < nd; ++dir) {
    torch::Tensor src = floats({d.t, d.b, d.f}), dst = floats({d.t, d.b, d.h});
    float* s = src.data_ptr<float>();
    to_sequence(xs, d.f, 0, d.f, map, dir, d, s);
    torch::Tensor ws;
    if (training) ws = workspaces().take(p.forward_pd.workspace_desc().get_size());
    const GruWeights& w = *dirs[static_cast<size_t>(dir)];
    const auto packed = caches && !training ? caches[dir].impl().get(p, d, w) : pack(p, d, w);
    run_forward(p, *packed, s, dst.data_ptr<float>(), training ? ws.data_ptr() : nullptr);
    to_window(dst.data_ptr<float>(), d.h, dir * d.h, nd * d.h, map, dir, d, out, false);
    if (training) r.saved.insert(r.saved.end(), {src, dst, ws});
  }
  return r;
}

class WindowGruFunction : public torch::autograd::Function<WindowGruFunction> {
 public:
  // weights: 4 tensors per direction (weight_ih, weight_hh, bias_ih, bias_hh).
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const std::vector<int64_t>& lengths, at::TensorList weight_list) {
    // A TensorList (not a vector) so that apply() tracks every weight.
    const torch::autograd::variable_list weights(weight_list.begin(), weight_list.end());
    std::vector<GruWeights> w;
    for (size_t i = 0; i + 3 < weights.size(); i += 4)
      w.push_back({weights[i], weights[i + 1], weights[i + 2], weights[i + 3]});
    std::vector<const GruWeights*> dirs;
    for (const auto& g : w) dirs.push_back(&g);
    ForwardResult r = window_forward(x, lengths, dirs, /*training=*/true, nullptr);
    ctx->save_for_backward(weights);
    ctx->saved_data["lengths"] = lengths;
    ctx->saved_data["buffers"] = r.saved;
    ctx->saved_data["input_size"] = x.size(2);
    return r.out;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad_outputs);
};

torch::autograd::variable_list WindowGruFunction::backward(torch::autograd::AutogradContext* ctx,
                                                           torch::autograd::variable_list grad_outputs) {
  const auto weights = ctx->get_saved_variables();
  const auto lengths = ctx->saved_data["lengths"].toIntVector();
  const auto buffers = ctx->saved_data["buffers"].toTensorVector();
  const int64_t nd = static_cast<int64_t>(weights.size() / 4);
  const torch::Tensor grad = grad_outputs[0].to(torch::kFloat).contiguous();
  const Dims d{grad.size(0), grad.size(1), ctx->saved_data["input_size"].toInt(), weights[1].size(1)};
  at::internal::lazy_init_num_threads();
  const Primitives& p = primitives({d.t, d.b, d.f, d.h, true});
  const auto& pd = p.backward_pd;
  const TimeMap map{d.t, lengths};
  torch::Tensor dx = torch::zeros({d.b, d.t, d.f}, torch::kFloat);
  float* dxs = dx.data_ptr<float>();
  const float* g = grad.data_ptr<float>();
  // The gradient for the input (nullptr) and one per weight tensor.
  torch::autograd::variable_list grads;
  grads.reserve(weights.size());
  std::vector<float> w_layer(static_cast<size_t>(3 * d.h * d.f)), w_iter(static_cast<size_t>(3 * d.h * d.h)),
      bias(static_cast<size_t>(4 * d.h)), dw_layer(w_layer.size()), dw_iter(w_iter.size()), dbias(bias.size());
  for (int64_t dir = 0; dir < nd; ++dir) {
    const GruWeights w{weights[4 * dir], weights[4 * dir + 1], weights[4 * dir + 2], weights[4 * dir + 3]};
    const torch::Tensor& src = buffers[static_cast<size_t>(3 * dir)];
    const torch::Tensor& dst = buffers[static_cast<size_t>(3 * dir + 1)];
    const torch::Tensor& ws = buffers[static_cast<size_t>(3 * dir + 2)];
    torch::Tensor ddst = floats({d.t, d.b, d.h}), dsrc = floats({d.t, d.b, d.f});
    float* dd = ddst.data_ptr<float>();
    to_sequence(g, d.h, dir * d.h, nd * d.h, map, static_cast<int>(dir), d, dd);
    pack_ldgoi(w.weight_ih, d.f, d.h, w_layer.data());
    pack_ldgoi(w.weight_hh, d.h, d.h, w_iter.data());
    pack_bias(w, d.h, bias.data());
    // oneDNN accumulates into the weight gradients.
    std::fill(dw_layer.begin(), dw_layer.end(), 0.0f);
    std::fill(dw_iter.begin(), dw_iter.end(), 0.0f);
    std::fill(dbias.begin(), dbias.end(), 0.0f);
    std::unordered_map<int, memory> args{
        {DNNL_ARG_SRC_LAYER, memory(pd.src_layer_desc(), engine(), src.data_ptr())},
        {DNNL_ARG_WEIGHTS_LAYER, memory(pd.weights_layer_desc(), engine(), w_layer.data())},
        {DNNL_ARG_WEIGHTS_ITER, memory(pd.weights_iter_desc(), engine(), w_iter.data())},
        {DNNL_ARG_BIAS, memory(pd.bias_desc(), engine(), bias.data())},
        {DNNL_ARG_DST_LAYER, memory(pd.dst_layer_desc(), engine(), dst.data_ptr())},
        {DNNL_ARG_DIFF_DST_LAYER, memory(pd.diff_dst_layer_desc(), engine(), dd)},
        {DNNL_ARG_WORKSPACE, memory(pd.workspace_desc(), engine(), ws.data_ptr())},
        {DNNL_ARG_DIFF_SRC_LAYER, memory(pd.diff_src_layer_desc(), engine(), dsrc.data_ptr())},
        {DNNL_ARG_DIFF_WEIGHTS_LAYER, memory(pd.diff_weights_layer_desc(), engine(), dw_layer.data())},
        {DNNL_ARG_DIFF_WEIGHTS_ITER, memory(pd.diff_weights_iter_desc(), engine(), dw_iter.data())},
        {DNNL_ARG_DIFF_BIAS, memory(pd.diff_bias_desc(), engine(), dbias.data())},
        {DNNL_ARG_SCRATCHPAD,
         memory(pd.scratchpad_desc(), engine(), scratchpad(pd.scratchpad_desc().get_size()))}};
    p.backward.execute(stream(), args);
    stream().wait();
    to_window(dsrc.data_ptr<float>(), d.f, 0, d.f, map, static_cast<int>(dir), d, dxs, true);
    torch::Tensor gw_ih = floats({3 * d.h, d.f}), gw_hh = floats({3 * d.h, d.h});
    unpack_ldigo(dw_layer.data(), d.f, d.h, gw_ih);
    unpack_ldigo(dw_iter.data(), d.h, d.h, gw_hh);
    torch::Tensor gb_ih = floats({3 * d.h}), gb_hh = floats({3 * d.h});
    float* bi = gb_ih.data_ptr<float>();
    float* bh = gb_hh.data_ptr<float>();
    for (int64_t o = 0; o < d.h; ++o) {
      bi[d.h + o] = bh[d.h + o] = dbias[static_cast<size_t>(o)];  // z
      bi[o] = bh[o] = dbias[static_cast<size_t>(d.h + o)];        // r
      bi[2 * d.h + o] = dbias[static_cast<size_t>(2 * d.h + o)];  // n, input part
      bh[2 * d.h + o] = dbias[static_cast<size_t>(3 * d.h + o)];  // n, hidden part
    }
    grads.insert(grads.end(), {gw_ih, gw_hh, gb_ih, gb_hh});
  }
  // forward's inputs: x, lengths (no gradient), then the weights.
  torch::autograd::variable_list out{dx, torch::Tensor()};
  out.insert(out.end(), grads.begin(), grads.end());
  return out;
}

// With every weight frozen (saliency wants the window's gradient only), the
// GRU is computed by hand (oneDNN's sgemm for the products, Eigen and plain
// loops for the gates, for this machine's vector width): the forward keeps
// each step's gates, and the backward computes the input's gradient alone.
// oneDNN's backward always computes the weight gradients too, and its bias
// gradient is a scalar loop (docs/gru_kernels.md, "exac explain's time");
// saliency runs two backwards per forward (policy, value), which share the
// saved gates.
using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstMap = Eigen::Map<const RowMatrix>;
using MutableMap = Eigen::Map<RowMatrix>;
constexpr int64_t kFrozenRows = 128;  // rows per block (their gates for every step fit in the L2 cache)

// C = op(A) op(B) + beta C, row-major, by oneDNN's sgemm (its JIT kernels
// for this processor: 13% less time than Eigen's for saliency,
// docs/gru_kernels.md).
void sgemm(char ta, char tb, int64_t m, int64_t n, int64_t k, const float* a, int64_t lda, const float* b, int64_t ldb,
           float beta, float* c, int64_t ldc) {
  if (dnnl_sgemm(ta, tb, m, n, k, 1.0f, a, lda, b, ldb, beta, c, ldc) != dnnl_success)
    throw std::runtime_error("oneDNN's sgemm failed");
}

// Rows [b0, b0 + nb) of one direction forward over src [T, B, F]: dst
// [T, B, H] and, per step, gates [T, B, 4H]: r, z, n and W_hn h + b_hn
// (PyTorch's gates). A block of rows runs all its steps before the next
// block starts, so that its gates stay in the cache for its next step.
void frozen_forward(const GruWeights& w, const Dims& d, int64_t b0, int64_t nb, const float* src, float* dst,
                    float* gates) {
  const int64_t h = d.h;
  const Eigen::Map<const Eigen::RowVectorXf> b_ih(w.bias_ih.data_ptr<float>(), 3 * h),
      b_hh(w.bias_hh.data_ptr<float>(), 3 * h);
  RowMatrix gi(nb, 3 * h), gh(nb, 3 * h);
  for (int64_t t = 0; t < d.t; ++t) {
    const int64_t row = t * d.b + b0, previous = (t - 1) * d.b + b0;
    gi.rowwise() = b_ih;
    sgemm('N', 'T', nb, 3 * h, d.f, src + row * d.f, d.f, w.weight_ih.data_ptr<float>(), d.f, 1.0f, gi.data(), 3 * h);
    gh.rowwise() = b_hh;  // h_{-1} = 0
    if (t > 0)
      sgemm('N', 'T', nb, 3 * h, h, dst + previous * h, h, w.weight_hh.data_ptr<float>(), h, 1.0f, gh.data(), 3 * h);
    MutableMap g(gates + row * 4 * h, nb, 4 * h), out(dst + row * h, nb, h);
    g.leftCols(2 * h) = (gi.leftCols(2 * h) + gh.leftCols(2 * h)).array().logistic();
    g.rightCols(h) = gh.rightCols(h);
    g.middleCols(2 * h, h) = (gi.rightCols(h).array() + g.leftCols(h).array() * gh.rightCols(h).array()).tanh();
    const auto z = g.middleCols(h, h).array(), n = g.middleCols(2 * h, h).array();
    if (t == 0)
      out = ((1.0f - z) * n).matrix();
    else
      out = ((1.0f - z) * n + z * ConstMap(dst + previous * h, nb, h).array()).matrix();
  }
}

// One row of one step of frozen_backward: from the gates (r, z, n, ghn), the
// output's gradient and the previous output, the gradients of the input
// gates (dgi) and of the hidden gates (dgh); carry goes in as the gradient
// from the later step and comes out as its direct part (z dh). Restrict
// pointers, so that the compiler vectorises the loop.
void frozen_step_row(int64_t h, const float* __restrict g, const float* __restrict up, const float* __restrict hp,
                     float* __restrict carry, float* __restrict dgi, float* __restrict dgh) {
  for (int64_t u = 0; u < h; ++u) {
    const float r = g[u], z = g[h + u], n = g[2 * h + u], ghn = g[3 * h + u];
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

// Rows [b0, b0 + nb) of the input's gradient dsrc [T, B, F] from the
// output's, ddst [T, B, H]: h_t = (1 - z) n + z h_{t-1} with
// n = tanh(gi_n + r ghn), r = sigmoid(gi_r + gh_r), z = sigmoid(gi_z + gh_z).
void frozen_backward(const GruWeights& w, const Dims& d, int64_t b0, int64_t nb, const float* dst,
                     const float* gates, const float* ddst, float* dsrc) {
  const int64_t h = d.h;
  RowMatrix dgi(nb, 3 * h), dgh(nb, 3 * h), carry = RowMatrix::Zero(nb, h);
  const std::vector<float> zeros(static_cast<size_t>(h), 0.0f);  // h_{-1}
  for (int64_t t = d.t - 1; t >= 0; --t) {
    const int64_t row = t * d.b + b0;
    for (int64_t i = 0; i < nb; ++i)
      frozen_step_row(h, gates + (row + i) * 4 * h, ddst + (row + i) * h,
                      t > 0 ? dst + (row - d.b + i) * h : zeros.data(), carry.row(i).data(), dgi.row(i).data(),
                      dgh.row(i).data());
    sgemm('N', 'N', nb, h, 3 * h, dgh.data(), 3 * h, w.weight_hh.data_ptr<float>(), h, 1.0f, carry.data(), h);
    sgemm('N', 'N', nb, d.f, 3 * h, dgi.data(), 3 * h, w.weight_ih.data_ptr<float>(), d.f, 0.0f, dsrc + row * d.f, d.f);
  }
}

class FrozenGruFunction : public torch::autograd::Function<FrozenGruFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x,
                               const std::vector<int64_t>& lengths, at::TensorList weight_list) {
    const torch::autograd::variable_list weights(weight_list.begin(), weight_list.end());
    const torch::Tensor xc = x.contiguous();
    const int64_t nd = static_cast<int64_t>(weights.size() / 4);
    std::vector<GruWeights> w;
    for (int64_t i = 0; i < nd; ++i) {
      w.push_back({weights[4 * i].contiguous(), weights[4 * i + 1].contiguous(), weights[4 * i + 2].contiguous(),
                   weights[4 * i + 3].contiguous()});
    }
    const Dims d = dims_of(xc, w[0]);
    TORCH_CHECK(static_cast<int64_t>(lengths.size()) == d.b, "onednn_window_gru: ", lengths.size(),
                " lengths for a batch of ", d.b);
    for (const auto& wd : w) check_weights(wd, d);
    at::internal::lazy_init_num_threads();  // sgemm's OpenMP team follows at::set_num_threads
    const TimeMap map{d.t, lengths};
    torch::Tensor out = floats({d.b, d.t, nd * d.h});
    std::vector<torch::Tensor> saved;
    for (int dir = 0; dir < nd; ++dir) {
      torch::Tensor src = floats({d.t, d.b, d.f}), dst = floats({d.t, d.b, d.h}), gates = floats({d.t, d.b, 4 * d.h});
      to_sequence(xc.data_ptr<float>(), d.f, 0, d.f, map, dir, d, src.data_ptr<float>());
      for (int64_t b0 = 0; b0 < d.b; b0 += kFrozenRows)
        frozen_forward(w[static_cast<size_t>(dir)], d, b0, std::min(kFrozenRows, d.b - b0), src.data_ptr<float>(),
                       dst.data_ptr<float>(), gates.data_ptr<float>());
      to_window(dst.data_ptr<float>(), d.h, dir * d.h, nd * d.h, map, dir, d, out.data_ptr<float>(), false);
      saved.insert(saved.end(), {dst, gates});
    }
    ctx->save_for_backward(weights);
    ctx->saved_data["lengths"] = lengths;
    ctx->saved_data["buffers"] = saved;
    ctx->saved_data["input_size"] = d.f;
    return out;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad_outputs) {
    const auto weights = ctx->get_saved_variables();
    const auto lengths = ctx->saved_data["lengths"].toIntVector();
    const auto buffers = ctx->saved_data["buffers"].toTensorVector();
    const int64_t nd = static_cast<int64_t>(weights.size() / 4);
    const torch::Tensor grad = grad_outputs[0].to(torch::kFloat).contiguous();
    const Dims d{grad.size(0), grad.size(1), ctx->saved_data["input_size"].toInt(), weights[1].size(1)};
    at::internal::lazy_init_num_threads();
    const TimeMap map{d.t, lengths};
    torch::Tensor dx = torch::zeros({d.b, d.t, d.f}, torch::kFloat);
    torch::Tensor ddst = floats({d.t, d.b, d.h}), dsrc = floats({d.t, d.b, d.f});
    for (int dir = 0; dir < nd; ++dir) {
      const GruWeights w{weights[4 * dir].contiguous(), weights[4 * dir + 1].contiguous(),
                         weights[4 * dir + 2].contiguous(), weights[4 * dir + 3].contiguous()};
      to_sequence(grad.data_ptr<float>(), d.h, dir * d.h, nd * d.h, map, dir, d, ddst.data_ptr<float>());
      const float* dst = buffers[static_cast<size_t>(2 * dir)].data_ptr<float>();
      const float* gates = buffers[static_cast<size_t>(2 * dir + 1)].data_ptr<float>();
      for (int64_t b0 = 0; b0 < d.b; b0 += kFrozenRows)
        frozen_backward(w, d, b0, std::min(kFrozenRows, d.b - b0), dst, gates, ddst.data_ptr<float>(),
                        dsrc.data_ptr<float>());
      to_window(dsrc.data_ptr<float>(), d.f, 0, d.f, map, dir, d, dx.data_ptr<float>(), true);
    }
    // forward's inputs: x, lengths, then the (frozen) weights.
    torch::autograd::variable_list out{dx, torch::Tensor()};
    out.resize(2 + weights.size());
    return out;
  }
};

}  // namespace

torch::Tensor onednn_window_gru(const torch::Tensor& x, const std::vector<int64_t>& lengths,
                                const GruWeights& forward, const GruWeights* backward, GruWeightCache* caches) {
  TORCH_CHECK(x.device().is_cpu(), "onednn_window_gru: oneDNN runs on the CPU, got a tensor on ", x.device());
  const torch::Tensor xf = x.to(torch::kFloat);
  torch::autograd::variable_list weights{forward.weight_ih, forward.weight_hh, forward.bias_ih, forward.bias_hh};
  if (backward)
    weights.insert(weights.end(), {backward->weight_ih, backward->weight_hh, backward->bias_ih, backward->bias_hh});
  bool weights_need_grad = false;
  for (const auto& w : weights) weights_need_grad = weights_need_grad || w.requires_grad();
  if (torch::GradMode::is_enabled() && weights_need_grad)
    return WindowGruFunction::apply(xf, lengths, at::TensorList(weights));
  if (torch::GradMode::is_enabled() && xf.requires_grad())
    return FrozenGruFunction::apply(xf, lengths, at::TensorList(weights));
  std::vector<const GruWeights*> dirs{&forward};
  if (backward) dirs.push_back(backward);
  return window_forward(xf, lengths, dirs, /*training=*/false, caches).out;
}

#endif  // EXAC_HAVE_ONEDNN

}  // namespace exac::models
