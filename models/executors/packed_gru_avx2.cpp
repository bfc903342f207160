// The inference GRU's kernels for avx2 (flags: CMakeLists.txt).
#define EXAC_KERNEL_NAMESPACE avx2
#define EXAC_KERNEL_LABEL "avx2"
#include "models/executors/packed_gru_kernels.hpp"
