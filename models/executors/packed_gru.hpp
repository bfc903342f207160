#pragma once
// The GRU's forward as exac's own kernel, without LibTorch (acting,
// collection, evaluation, the explain recording; and the hand GRU's forward
// for training and saliency, which keeps the gates): PyTorch's GRU cell
// (gates r, z, n; n = tanh(W_in x + b_in + r (W_hn h + b_hn))) over a
// sequence, with the weights repacked once per parameter version into panels
// of one vector register's width (16 floats with AVX-512), and each step's
// product, gates and new state computed in one pass while the products' sums
// are still in registers. General BLAS calls pack their weights on every
// call, and at B = 16 that packing costs about as much as the product
// (docs/gru_kernels.md, "The inference GRU").
//
// Every sum runs over k in order, with fused multiply-adds where the
// processor has them, and the logistic and tanh are one formula for every
// vector width: the same bits with AVX-512 and with AVX2, another rounding
// without FMA (docs/gru_kernels.md).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace exac::models {

struct PackedKernels;  // models/executors/packed_gru_variants.hpp

// The kernels this processor runs, best first: "avx512" (AVX-512F with FMA),
// "avx2" (AVX2 with FMA), "sse2" (any x86-64). Chosen at run time, so a
// portable build runs the processor's best too. avx512 and avx2 give the
// same bits; sse2 has no FMA and rounds differently.
std::vector<std::string> packed_kernels();

// W [n, k] (row-major, PyTorch's layout of a Linear's or a GRU's weight) for
// products out += a W^T with few rows a: panel p holds L output columns
// (L: the floats of one vector register of the kernels, 16 for avx512) as k
// rows of L floats. Columns beyond n are zero.
class PackedWeight {
 public:
  PackedWeight() = default;
  // kernels: one of packed_kernels(), or empty for the best (throws
  // std::invalid_argument for one this processor cannot run).
  PackedWeight(const float* w, int64_t n, int64_t k, const std::string& kernels = "");

  int64_t n() const { return n_; }
  int64_t k() const { return k_; }
  int64_t padded() const;  // n rounded up to a multiple of L
  const char* kernels() const;

  // out[rows, padded()] (row stride ldo) += a[rows, k] (row stride lda) W^T.
  void multiply_add(const float* a, int64_t lda, int64_t rows, float* out, int64_t ldo) const;

 private:
  friend class PackedGru;
  const PackedKernels* kernels_ = nullptr;
  int64_t n_ = 0, k_ = 0, panels_ = 0;
  std::shared_ptr<float> data_;  // panels_ x k_ x L floats, 64-byte aligned
};

// One direction of a GRU, input size f, hidden size h (any), from PyTorch's
// weight_ih [3h, f], weight_hh [3h, h], bias_ih [3h], bias_hh [3h]. Hidden
// units are taken L at a time (one panel's width; padded with units whose
// weights are zero), and each block's three gates are neighbouring panels.
class PackedGru {
 public:
  PackedGru(const float* weight_ih, const float* weight_hh, const float* bias_ih, const float* bias_hh, int64_t f,
            int64_t h, const std::string& kernels = "");

  int64_t input_size() const { return f_; }
  int64_t hidden_size() const { return h_; }
  const char* kernels() const { return hh_.kernels(); }

  int64_t units() const { return hh_.padded() / 3; }  // h rounded up to whole blocks

  // Rows [b0, b0 + nb) of a batch of b sequences: src [t, b, f] -> dst
  // [t, b, h], every step's state. gates (or nullptr): [t, b, 4 units()],
  // each step's r, z, n and W_hn h + b_hn (PyTorch's gates, units() apart),
  // what the hand GRU's backward needs. h0 (or nullptr: zeros): [b, h], the
  // state before step 0 (carried memory); keep (or nullptr: all kept):
  // [t, b], 0 where a row's state is reset to zero before that step (an
  // episode's start), 1 elsewhere.
  void run(const float* src, int64_t t, int64_t b, int64_t b0, int64_t nb, float* dst, float* gates = nullptr,
           const float* h0 = nullptr, const float* keep = nullptr) const;

 private:
  int64_t f_, h_, blocks_ = 0;  // blocks_: hidden units / L, rounded up
  PackedWeight ih_, hh_;        // rows in block order: (block, gate, unit); hh_'s kernels run the steps
  std::vector<float> bias_;     // the input gates' bias in that order: b_ir + b_hr, b_iz + b_hz, b_in
  std::vector<float> bias_hn_;  // b_hn per padded unit
};

}  // namespace exac::models
