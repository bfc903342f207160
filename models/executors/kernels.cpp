#include "models/executors/kernels.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace exac::models {

const char* kernels_target() {
#ifdef EXAC_NATIVE_KERNELS
  return "native";
#else
  return "portable";
#endif
}

void masked_softmax(float* v, const float* mask, int64_t n) {
  float top = -std::numeric_limits<float>::infinity();
  for (int64_t i = 0; i < n; ++i)
    if (!mask || mask[i] > 0) top = std::max(top, v[i]);
  float sum = 0;
  for (int64_t i = 0; i < n; ++i) {
    v[i] = (!mask || mask[i] > 0) ? std::exp(v[i] - top) : 0.0f;
    sum += v[i];
  }
  for (int64_t i = 0; i < n; ++i) v[i] /= sum;
}

}  // namespace exac::models
