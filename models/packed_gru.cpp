#include "models/packed_gru.hpp"

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#include <new>
#include <utility>

// Vectors of 16 floats pass between this file's own functions only (all in
// the anonymous namespace), so the ABI note for builds without AVX-512 is moot.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace exac::models {
namespace {

// 16 floats: one AVX-512 register where the build has it (EXAC_NATIVE), two
// AVX or four SSE registers otherwise; GCC's vector extension either way.
typedef float Vec __attribute__((vector_size(64)));
typedef float VecUnaligned __attribute__((vector_size(64), aligned(4)));
typedef int32_t VecInt __attribute__((vector_size(64)));
constexpr int64_t kLanes = PackedWeight::kLanes;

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

constexpr int kMaxRows = 4;    // rows per tile
constexpr int kMaxPanels = 6;  // panels per tile: 4 x 6 accumulators (of 32 AVX-512 registers)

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

template <int R, int... C>
constexpr std::array<ProductTile, sizeof...(C)> product_row(std::integer_sequence<int, C...>) {
  return {&product_tile<R, C + 1>...};
}
template <int... R>
constexpr std::array<std::array<ProductTile, kMaxPanels>, sizeof...(R)> product_tiles(std::integer_sequence<int, R...>) {
  return {product_row<R + 1>(std::make_integer_sequence<int, kMaxPanels>{})...};
}
constexpr auto kProductTiles = product_tiles(std::make_integer_sequence<int, kMaxRows>{});  // [R - 1][C - 1]

// --- The GRU step ---

// R rows and J blocks of 16 hidden units of one step: the hidden products
// (W_hr h, W_hz h, W_hn h per block: 3 R J accumulators) start from the input
// gates gi (r and z with both biases, see PackedGru) and b_hn, then
// r = s(.), z = s(.), n = tanh(gi_n + r (W_hn h + b_hn)), h' = (1 - z) n + z h.
// prev: h_{t-1} (row stride ldh, all its units: the products need every
// one), or nullptr for h_{-1} = 0; block: the first block's index; the other
// pointers at the first block: w its r panel, gi [R, ...] (row stride ldg),
// out h_t (row stride ldh).
template <int R, int J>
void step_tile(const float* __restrict prev, int64_t ldh, const float* __restrict w, int64_t k, int64_t block,
               const float* __restrict gi, int64_t ldg, const float* __restrict bias_hn, float* __restrict out) {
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
    }
}

using StepTile = void (*)(const float*, int64_t, const float*, int64_t, int64_t, const float*, int64_t, const float*,
                          float*);

constexpr int kStepRows[] = {8, 4, 2, 1};  // row tiles, largest first
constexpr int kMaxBlocks = 4;              // blocks per tile
constexpr int blocks_for(int rows) { return rows >= 8 ? 1 : rows >= 4 ? 2 : 4; }  // 3 R J <= 24 accumulators

template <int R, int... J>
constexpr std::array<StepTile, sizeof...(J)> step_row(std::integer_sequence<int, J...>) {
  return {&step_tile<R, J + 1>...};
}
constexpr std::array<std::array<StepTile, kMaxBlocks>, 4> kStepTiles = {
    step_row<8>(std::make_integer_sequence<int, kMaxBlocks>{}), step_row<4>(std::make_integer_sequence<int, kMaxBlocks>{}),
    step_row<2>(std::make_integer_sequence<int, kMaxBlocks>{}), step_row<1>(std::make_integer_sequence<int, kMaxBlocks>{})};

float* aligned_floats(std::shared_ptr<float>& owner, size_t count) {
  void* p = nullptr;
  if (posix_memalign(&p, 64, sizeof(float) * (count > 0 ? count : 1)) != 0) throw std::bad_alloc();
  owner.reset(static_cast<float*>(p), std::free);
  return owner.get();
}

}  // namespace

PackedWeight::PackedWeight(const float* w, int64_t n, int64_t k) : n_(n), k_(k), panels_((n + kLanes - 1) / kLanes) {
  const size_t count = static_cast<size_t>(panels_ * k_ * kLanes);
  float* d = aligned_floats(data_, count);
  std::memset(d, 0, sizeof(float) * count);
  for (int64_t col = 0; col < n; ++col)
    for (int64_t i = 0; i < k; ++i) d[((col / kLanes) * k + i) * kLanes + col % kLanes] = w[col * k + i];
}

void PackedWeight::multiply_add(const float* a, int64_t lda, int64_t rows, float* out, int64_t ldo) const {
  // Panels outer, rows inner: a tile's panels (6 x k x 64 bytes, 24 KB at
  // k = 64) stay in the L1 cache while every row passes over them.
  for (int64_t p0 = 0; p0 < panels_; p0 += kMaxPanels) {
    const int64_t c = std::min<int64_t>(kMaxPanels, panels_ - p0);
    for (int64_t r0 = 0; r0 < rows; r0 += kMaxRows) {
      const int64_t r = std::min<int64_t>(kMaxRows, rows - r0);
      kProductTiles[static_cast<size_t>(r - 1)][static_cast<size_t>(c - 1)](a + r0 * lda, lda, panel(p0), k_,
                                                                              out + r0 * ldo + p0 * kLanes, ldo);
    }
  }
}

PackedGru::PackedGru(const float* weight_ih, const float* weight_hh, const float* bias_ih, const float* bias_hh,
                     int64_t f, int64_t h)
    : f_(f), h_(h), blocks_((h + kLanes - 1) / kLanes) {
  // Rows in block order: row (block j, gate g, lane l) is PyTorch's row
  // g h + 16 j + l, or zero beyond h units.
  const int64_t rows = 3 * blocks_ * kLanes;
  std::vector<float> ih(static_cast<size_t>(rows * f), 0.0f), hh(static_cast<size_t>(rows * h), 0.0f);
  bias_.assign(static_cast<size_t>(rows), 0.0f);
  bias_hn_.assign(static_cast<size_t>(blocks_ * kLanes), 0.0f);
  for (int64_t j = 0; j < blocks_; ++j)
    for (int64_t g = 0; g < 3; ++g)
      for (int64_t l = 0; l < kLanes && j * kLanes + l < h; ++l) {
        const int64_t to = (3 * j + g) * kLanes + l, from = g * h + j * kLanes + l;
        std::memcpy(&ih[static_cast<size_t>(to * f)], weight_ih + from * f, sizeof(float) * static_cast<size_t>(f));
        std::memcpy(&hh[static_cast<size_t>(to * h)], weight_hh + from * h, sizeof(float) * static_cast<size_t>(h));
        bias_[static_cast<size_t>(to)] = g < 2 ? bias_ih[from] + bias_hh[from] : bias_ih[from];
        if (g == 2) bias_hn_[static_cast<size_t>(j * kLanes + l)] = bias_hh[from];
      }
  ih_ = PackedWeight(ih.data(), rows, f);
  hh_ = PackedWeight(hh.data(), rows, h);
}

void PackedGru::run(const float* src, int64_t t, int64_t b, int64_t b0, int64_t nb, float* dst) const {
  const int64_t units = blocks_ * kLanes, width = 3 * units;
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
  for (int64_t s = 0; s < t; ++s) {
    const float* prev = s > 0 ? state(s - 1) : nullptr;
    float* out = state(s);
    const float* g = gi + s * nb * width;
    int64_t r0 = 0;
    for (size_t shape = 0; shape < 4; ++shape) {
      const int rows = kStepRows[shape];
      for (; nb - r0 >= rows; r0 += rows)
        for (int64_t j0 = 0; j0 < blocks_; j0 += blocks_for(rows)) {
          const int64_t j = std::min<int64_t>(blocks_for(rows), blocks_ - j0);
          kStepTiles[shape][static_cast<size_t>(j - 1)](prev ? prev + r0 * ldh : nullptr, ldh, hh_.panel(3 * j0), h_,
                                                        j0, g + r0 * width + 3 * j0 * kLanes, width,
                                                        bias_hn_.data() + j0 * kLanes, out + r0 * ldh + j0 * kLanes);
        }
    }
  }
  if (!direct)
    for (int64_t s = 0; s < t; ++s)
      for (int64_t r = 0; r < nb; ++r)
        std::memcpy(dst + (s * b + b0 + r) * h_, padded + (s * nb + r) * units, sizeof(float) * static_cast<size_t>(h_));
}

}  // namespace exac::models
