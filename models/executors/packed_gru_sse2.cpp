// The inference GRU's kernels for sse2 (flags: CMakeLists.txt).
#define EXAC_KERNEL_NAMESPACE sse2
#define EXAC_KERNEL_LABEL "sse2"
#include "models/executors/packed_gru_kernels.hpp"
