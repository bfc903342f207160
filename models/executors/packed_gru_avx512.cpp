// The inference GRU's kernels for avx512 (flags: CMakeLists.txt).
#define EXAC_KERNEL_NAMESPACE avx512
#define EXAC_KERNEL_LABEL "avx512"
#include "models/executors/packed_gru_kernels.hpp"
