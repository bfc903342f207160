// The inference GRU's kernels for one instruction set (models/executors/packed_gru.hpp):
// included by packed_gru_avx512.cpp, packed_gru_avx2.cpp and
// packed_gru_sse2.cpp, each compiled with its own -m flags (CMakeLists.txt),
// with EXAC_KERNEL_NAMESPACE naming the variant. packed_gru.cpp picks one at
// run time for the processor. Nothing here may instantiate a template from
// outside this file (a linker could keep the AVX-512 copy for every variant).
#include <cstddef>
#include <cstdint>

#include "models/executors/packed_gru_variants.hpp"

// Vectors pass between this file's own functions only (all in an anonymous
// namespace), so GCC's note on their ABI is moot.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace exac::models::EXAC_KERNEL_NAMESPACE {
namespace {

// One vector register of this variant's instruction set (GCC's vector
// extension): 16 floats with AVX-512 and its 32 registers; 8 with AVX2, 4
// with SSE2, 16 registers. Vectors wider than the registers spilled every
// accumulator: 16-float vectors compiled for AVX2 took 37 times as long for
// a B = 16 BiGRU.
#if defined(__AVX512F__)
constexpr int64_t kLanes = 16;
constexpr int kAccumulators = 24;  // of 32 registers, the rest for panels and broadcasts
#elif defined(__AVX__)
constexpr int64_t kLanes = 8;
constexpr int kAccumulators = 12;  // of 16
#else
constexpr int64_t kLanes = 4;
constexpr int kAccumulators = 12;
#endif
typedef float Vec __attribute__((vector_size(4 * kLanes)));
typedef float VecUnaligned __attribute__((vector_size(4 * kLanes), aligned(4)));
typedef int32_t VecInt __attribute__((vector_size(4 * kLanes)));

inline Vec load(const float* p) { return *reinterpret_cast<const VecUnaligned*>(p); }
inline void store(float* p, const Vec& v) { *reinterpret_cast<VecUnaligned*>(p) = v; }

// exp(x) for x clamped to [-80, 80] (logistic and tanh are exact to float
// rounding well inside that range): x = n ln 2 + r with |r| <= ln 2 / 2,
// exp(r) by Cephes' minimax polynomial for expf (relative error about 1e-7),
// 2^n put in the exponent bits.
inline Vec exp_clamped(const Vec& in) {
  Vec x = in;
  const Vec hi = Vec{} + 80.0f, lo = Vec{} - 80.0f;
  x = x > hi ? hi : x;
  x = x < lo ? lo : x;
  const float shifter = 12582912.0f;  // 1.5 * 2^23: adding it rounds to an integer, kept in the low bits
  const Vec t = x * 1.44269504088896341f + shifter;
  const Vec n = t - shifter;
  Vec r = x - n * 0.693359375f;  // ln 2 in two parts, so that r keeps its bits
  r = r - n * -2.12194440e-4f;
  Vec p = r * 1.9875691500e-4f + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  const Vec y = p * (r * r) + r + 1.0f;
  // Vector casts keep the bits: t's low bits hold n; 2^n in the exponent.
  const VecInt bits = (((VecInt)t - 0x4B400000) + 127) << 23;
  return y * (Vec)bits;
}

inline Vec logistic(const Vec& x) { return 1.0f / (exp_clamped(-x) + 1.0f); }
inline Vec tanh_of(const Vec& x) { return 1.0f - 2.0f / (exp_clamped(x + x) + 1.0f); }

// --- The general product ---

constexpr int kMaxRows = 4;                                // rows per tile
constexpr int kMaxPanels = kAccumulators / kMaxRows;  // panels per tile: 6 (AVX-512) or 3

// out[R rows, C panels] += a[R, k] W^T over C consecutive panels from w.
template <int R, int C>
void product_tile(const float* __restrict a, int64_t lda, const float* __restrict w, int64_t k, float* __restrict out,
                  int64_t ldo) {
  Vec acc[R][C];
#pragma GCC unroll 8
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 8
    for (int c = 0; c < C; ++c) acc[r][c] = load(out + r * ldo + c * kLanes);
  for (int64_t i = 0; i < k; ++i) {
    Vec panel[C];
#pragma GCC unroll 8
    for (int c = 0; c < C; ++c) panel[c] = *reinterpret_cast<const Vec*>(w + (c * k + i) * kLanes);
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      const float s = a[r * lda + i];
#pragma GCC unroll 8
      for (int c = 0; c < C; ++c) acc[r][c] += panel[c] * s;
    }
  }
#pragma GCC unroll 8
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 8
    for (int c = 0; c < C; ++c) store(out + r * ldo + c * kLanes, acc[r][c]);
}

using ProductTile = void (*)(const float*, int64_t, const float*, int64_t, float*, int64_t);

// kProductTiles[R - 1][C - 1] (plain arrays: this file is compiled once per
// instruction set, so it instantiates no library template that the linker
// could merge across them).
template <int R>
struct ProductRow {  // every width up to 6; those beyond kMaxPanels are never called
  ProductTile c[6] = {&product_tile<R, 1>, &product_tile<R, 2>, &product_tile<R, 3>,
                      &product_tile<R, 4>, &product_tile<R, 5>, &product_tile<R, 6>};
};
const ProductRow<1> kProduct1;
const ProductRow<2> kProduct2;
const ProductRow<3> kProduct3;
const ProductRow<4> kProduct4;
const ProductTile* const kProductTiles[kMaxRows] = {kProduct1.c, kProduct2.c, kProduct3.c, kProduct4.c};

// --- The GRU step ---

// R rows and J blocks of kLanes hidden units of one step: the hidden products
// (W_hr h, W_hz h, W_hn h per block: 3 R J accumulators) start from the input
// gates gi (r and z with both biases, see PackedGru) and b_hn, then
// r = s(.), z = s(.), n = tanh(gi_n + r (W_hn h + b_hn)), h' = (1 - z) n + z h.
// prev: h_{t-1} (row stride ldh, all its units: the products need every
// one), or nullptr for h_{-1} = 0; block: the first block's index; the other
// pointers at the first block: w its r panel, gi [R, ...] (row stride ldg),
// out h_t (row stride ldh). gates (training, saliency: nullptr when acting):
// each row's r, z, n and W_hn h + b_hn, `units` apart (row stride 4 units),
// at the tile's first row, for the hand GRU's backward.
template <int R, int J>
void step_tile(const float* __restrict prev, int64_t ldh, const float* __restrict w, int64_t k, int64_t block,
               const float* __restrict gi, int64_t ldg, const float* __restrict bias_hn, float* __restrict out,
               float* __restrict gates, int64_t units) {
  Vec acc[R][J][3];
#pragma GCC unroll 8
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 4
    for (int j = 0; j < J; ++j) {
      acc[r][j][0] = load(gi + r * ldg + (3 * j) * kLanes);
      acc[r][j][1] = load(gi + r * ldg + (3 * j + 1) * kLanes);
      acc[r][j][2] = load(bias_hn + j * kLanes);
    }
  if (prev)
    for (int64_t i = 0; i < k; ++i) {
      Vec panel[J][3];
#pragma GCC unroll 4
      for (int j = 0; j < J; ++j)
#pragma GCC unroll 3
        for (int g = 0; g < 3; ++g) panel[j][g] = *reinterpret_cast<const Vec*>(w + ((3 * j + g) * k + i) * kLanes);
#pragma GCC unroll 8
      for (int r = 0; r < R; ++r) {
        const float s = prev[r * ldh + i];
#pragma GCC unroll 4
        for (int j = 0; j < J; ++j)
#pragma GCC unroll 3
          for (int g = 0; g < 3; ++g) acc[r][j][g] += panel[j][g] * s;
      }
    }
#pragma GCC unroll 8
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 4
    for (int j = 0; j < J; ++j) {
      const Vec reset = logistic(acc[r][j][0]), update = logistic(acc[r][j][1]);
      const Vec n = tanh_of(load(gi + r * ldg + (3 * j + 2) * kLanes) + reset * acc[r][j][2]);
      const Vec h = prev ? load(prev + r * ldh + (block + j) * kLanes) : Vec{};
      store(out + r * ldh + j * kLanes, (1.0f - update) * n + update * h);
      if (gates) {
        float* g = gates + r * 4 * units + (block + j) * kLanes;
        store(g, reset);
        store(g + units, update);
        store(g + 2 * units, n);
        store(g + 3 * units, acc[r][j][2]);
      }
    }
}

using StepTile = void (*)(const float*, int64_t, const float*, int64_t, int64_t, const float*, int64_t, const float*,
                          float*, float*, int64_t);

constexpr int kStepRows[] = {8, 4, 2, 1};  // row tiles, largest first
constexpr size_t kFirstShape = kAccumulators >= 24 ? 0 : 1;  // 8 rows need 24 accumulators
constexpr int kMaxBlocks = 4;              // blocks per tile
// 3 R J accumulators at most, 4 blocks at most (8 R: 1, 4: 2, 2: 4 with 24; 4 R: 1, 2: 2, 1: 4 with 12).
constexpr int blocks_for(int rows) {
  return kAccumulators / (3 * rows) < 1 ? 1 : kAccumulators / (3 * rows) > kMaxBlocks ? kMaxBlocks : kAccumulators / (3 * rows);
}

template <int R>
struct StepRow {
  StepTile j[kMaxBlocks] = {&step_tile<R, 1>, &step_tile<R, 2>, &step_tile<R, 3>, &step_tile<R, 4>};
};
const StepRow<8> kStep8;
const StepRow<4> kStep4;
const StepRow<2> kStep2;
const StepRow<1> kStep1;
const StepTile* const kStepTiles[4] = {kStep8.j, kStep4.j, kStep2.j, kStep1.j};  // as kStepRows

// rows [0, nb) of one step, every block: tiles of 8 (or 4), 4, 2, 1 rows.
void step(const float* prev, int64_t ldh, const float* w, int64_t k, int64_t blocks, const float* gi, int64_t ldg,
          const float* bias_hn, float* out, int64_t nb, float* gates, int64_t units) {
  int64_t r0 = 0;
  for (size_t shape = kFirstShape; shape < 4; ++shape) {
    const int rows = kStepRows[shape];
    for (; nb - r0 >= rows; r0 += rows)
      for (int64_t j0 = 0; j0 < blocks; j0 += blocks_for(rows)) {
        const int64_t j = blocks - j0 < blocks_for(rows) ? blocks - j0 : blocks_for(rows);
        kStepTiles[shape][j - 1](prev ? prev + r0 * ldh : nullptr, ldh, w + 3 * j0 * k * kLanes, k, j0,
                                 gi + r0 * ldg + 3 * j0 * kLanes, ldg, bias_hn + j0 * kLanes, out + r0 * ldh + j0 * kLanes,
                                 gates ? gates + r0 * 4 * units : nullptr, units);
      }
  }
}

// out[rows, panels * kLanes] += a[rows, k] W^T. Panels outer, rows inner: a
// tile's panels (6 x k x 64 bytes with AVX-512, 24 KB at k = 64) stay in
// the L1 cache while every row passes over them.
void product(const float* a, int64_t lda, int64_t rows, const float* w, int64_t panels, int64_t k, float* out,
             int64_t ldo) {
  for (int64_t p0 = 0; p0 < panels; p0 += kMaxPanels) {
    const int64_t c = panels - p0 < kMaxPanels ? panels - p0 : kMaxPanels;
    for (int64_t r0 = 0; r0 < rows; r0 += kMaxRows) {
      const int64_t r = rows - r0 < kMaxRows ? rows - r0 : kMaxRows;
      kProductTiles[r - 1][c - 1](a + r0 * lda, lda, w + p0 * k * kLanes, k, out + r0 * ldo + p0 * kLanes, ldo);
    }
  }
}

}  // namespace

const PackedKernels kernels = {EXAC_KERNEL_LABEL, kLanes, &product, &step};

}  // namespace exac::models::EXAC_KERNEL_NAMESPACE
