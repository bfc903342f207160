#pragma once
// The inference GRU's kernels, one table per instruction set
// (models/executors/packed_gru_kernels.hpp compiled three times); internal to
// models/executors/packed_gru.cpp and its tests.
#include <cstdint>

namespace exac::models {

struct PackedKernels {
  const char* name;  // avx512, avx2, sse2
  int64_t lanes;     // floats per vector register, the panels' width
  // out[rows, panels * lanes] (row stride ldo) += a[rows, k] (row stride lda) W^T, W packed from w.
  void (*product)(const float* a, int64_t lda, int64_t rows, const float* w, int64_t panels, int64_t k, float* out,
                  int64_t ldo);
  // One GRU step for rows [0, nb) and every block (PackedGru::run); gates:
  // nullptr, or each row's r, z, n, W_hn h + b_hn, `units` apart.
  void (*step)(const float* prev, int64_t ldh, const float* w, int64_t k, int64_t blocks, const float* gi,
               int64_t ldg, const float* bias_hn, float* out, int64_t nb, float* gates, int64_t units);
};

namespace avx512 {
extern const PackedKernels kernels;  // AVX-512F with FMA
}
namespace avx2 {
extern const PackedKernels kernels;  // AVX2 with FMA
}
namespace sse2 {
extern const PackedKernels kernels;  // any x86-64
}

}  // namespace exac::models
