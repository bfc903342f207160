#pragma once
// The models' kernels without LibTorch: small float loops shared by the
// heads' executors (models/executors/head_inference.cpp and
// head_training.cpp), and what this build has.
#include <cstdint>

namespace exac::models {

// Softmax of n scores in place; masked entries (mask <= 0) get 0, as
// softmax over -inf does. mask nullptr: every entry counts.
void masked_softmax(float* v, const float* mask, int64_t n);

// True when this exac was built with oneDNN (libdnnl-dev).
bool onednn_available();
// "native" when models/ was compiled for the build machine's processor
// (EXAC_NATIVE, docs/gru_kernels.md "Native code"), "portable" otherwise.
const char* kernels_target();

}  // namespace exac::models
