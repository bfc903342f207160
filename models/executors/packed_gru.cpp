#include "models/executors/packed_gru.hpp"

#include <cstdlib>
#include <cstring>
#include <new>
#include <stdexcept>

#include "models/executors/packed_gru_variants.hpp"

namespace exac::models {
namespace {

// The kernels this processor runs, best first. FMA with AVX2 and AVX-512 is
// what their code assumes (and gives both the same bits).
std::vector<const PackedKernels*> supported() {
  __builtin_cpu_init();
  std::vector<const PackedKernels*> k;
  const bool fma = __builtin_cpu_supports("fma");
  if (fma && __builtin_cpu_supports("avx512f")) k.push_back(&avx512::kernels);
  if (fma && __builtin_cpu_supports("avx2")) k.push_back(&avx2::kernels);
  k.push_back(&sse2::kernels);
  return k;
}

const std::vector<const PackedKernels*>& available() {
  static const std::vector<const PackedKernels*> kernels = supported();
  return kernels;
}

const PackedKernels* choose(const std::string& name) {
  if (name.empty()) return available().front();
  for (const auto* k : available())
    if (name == k->name) return k;
  throw std::invalid_argument("inference GRU kernel '" + name + "' does not run on this processor");
}

float* aligned_floats(std::shared_ptr<float>& owner, size_t count) {
  void* p = nullptr;
  if (posix_memalign(&p, 64, sizeof(float) * (count > 0 ? count : 1)) != 0) throw std::bad_alloc();
  owner.reset(static_cast<float*>(p), std::free);
  return owner.get();
}

}  // namespace

std::vector<std::string> packed_kernels() {
  std::vector<std::string> names;
  for (const auto* k : available()) names.emplace_back(k->name);
  return names;
}

PackedWeight::PackedWeight(const float* w, int64_t n, int64_t k, const std::string& kernels)
    : kernels_(choose(kernels)), n_(n), k_(k) {
  const int64_t lanes = kernels_->lanes;
  panels_ = (n + lanes - 1) / lanes;
  const size_t count = static_cast<size_t>(panels_ * k_ * lanes);
  float* d = aligned_floats(data_, count);
  std::memset(d, 0, sizeof(float) * count);
  for (int64_t col = 0; col < n; ++col)
    for (int64_t i = 0; i < k; ++i) d[((col / lanes) * k + i) * lanes + col % lanes] = w[col * k + i];
}

int64_t PackedWeight::padded() const { return kernels_ ? panels_ * kernels_->lanes : 0; }

const char* PackedWeight::kernels() const { return kernels_ ? kernels_->name : ""; }

void PackedWeight::multiply_add(const float* a, int64_t lda, int64_t rows, float* out, int64_t ldo) const {
  if (rows > 0) kernels_->product(a, lda, rows, data_.get(), panels_, k_, out, ldo);
}

PackedGru::PackedGru(const float* weight_ih, const float* weight_hh, const float* bias_ih, const float* bias_hh,
                     int64_t f, int64_t h, const std::string& kernels)
    : f_(f), h_(h) {
  const PackedKernels* chosen = choose(kernels);
  const int64_t lanes = chosen->lanes;
  blocks_ = (h + lanes - 1) / lanes;
  // Rows in block order: row (block j, gate g, lane l) is PyTorch's row
  // g h + lanes j + l, or zero beyond h units.
  const int64_t rows = 3 * blocks_ * lanes;
  std::vector<float> ih(static_cast<size_t>(rows * f), 0.0f), hh(static_cast<size_t>(rows * h), 0.0f);
  bias_.assign(static_cast<size_t>(rows), 0.0f);
  bias_hn_.assign(static_cast<size_t>(blocks_ * lanes), 0.0f);
  for (int64_t j = 0; j < blocks_; ++j)
    for (int64_t g = 0; g < 3; ++g)
      for (int64_t l = 0; l < lanes && j * lanes + l < h; ++l) {
        const int64_t to = (3 * j + g) * lanes + l, from = g * h + j * lanes + l;
        std::memcpy(&ih[static_cast<size_t>(to * f)], weight_ih + from * f, sizeof(float) * static_cast<size_t>(f));
        std::memcpy(&hh[static_cast<size_t>(to * h)], weight_hh + from * h, sizeof(float) * static_cast<size_t>(h));
        bias_[static_cast<size_t>(to)] = g < 2 ? bias_ih[from] + bias_hh[from] : bias_ih[from];
        if (g == 2) bias_hn_[static_cast<size_t>(j * lanes + l)] = bias_hh[from];
      }
  ih_ = PackedWeight(ih.data(), rows, f, chosen->name);
  hh_ = PackedWeight(hh.data(), rows, h, chosen->name);
}

void PackedGru::run(const float* src, int64_t t, int64_t b, int64_t b0, int64_t nb, float* dst, float* gates,
                    const float* h0, const float* keep) const {
  const int64_t units = this->units(), width = 3 * units;
  // The states go straight into dst when h is a whole number of blocks,
  // through a padded buffer otherwise.
  const bool direct = units == h_;
  thread_local std::vector<float> buffer;
  const size_t need = static_cast<size_t>(t * nb * (width + (direct ? 0 : units)));
  if (buffer.size() < need) buffer.resize(need);
  float* gi = buffer.data();
  float* padded = direct ? nullptr : gi + t * nb * width;
  const int64_t ldh = direct ? h_ : units;
  auto state = [&](int64_t s) { return direct ? dst + (s * b + b0) * h_ : padded + s * nb * units; };
  for (int64_t s = 0; s < t; ++s) {  // the input gates of every step: x W_ih^T + biases
    float* g = gi + s * nb * width;
    for (int64_t r = 0; r < nb; ++r) std::memcpy(g + r * width, bias_.data(), sizeof(float) * static_cast<size_t>(width));
    ih_.multiply_add(src + (s * b + b0) * f_, f_, nb, g, width);
  }
  // The state a step starts from: the last step's, or h0; where h0 is given or a row resets, a copy
  // (row stride ldh, padded units zero) with the reset rows zero.
  thread_local std::vector<float> start;
  auto previous = [&](int64_t s) -> const float* {
    const float* last = s > 0 ? state(s - 1) : nullptr;
    bool resets = false;
    if (keep)
      for (int64_t r = 0; r < nb && !resets; ++r) resets = keep[s * b + b0 + r] == 0.0f;
    if (s > 0 ? !resets : h0 == nullptr) return last;
    start.assign(static_cast<size_t>(nb * ldh), 0.0f);
    for (int64_t r = 0; r < nb; ++r)
      if (!keep || keep[s * b + b0 + r] != 0.0f)
        std::memcpy(start.data() + r * ldh, s > 0 ? last + r * ldh : h0 + (b0 + r) * h_,
                    sizeof(float) * static_cast<size_t>(h_));
    return start.data();
  };
  for (int64_t s = 0; s < t; ++s)
    hh_.kernels_->step(previous(s), ldh, hh_.data_.get(), h_, blocks_, gi + s * nb * width, width,
                       bias_hn_.data(), state(s), nb, gates ? gates + (s * b + b0) * 4 * units : nullptr,
                       units);
  if (!direct)
    for (int64_t s = 0; s < t; ++s)
      for (int64_t r = 0; r < nb; ++r)
        std::memcpy(dst + (s * b + b0 + r) * h_, padded + (s * nb + r) * units, sizeof(float) * static_cast<size_t>(h_));
}

}  // namespace exac::models
