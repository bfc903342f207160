#pragma once
// Small float loops shared by the heads' fused paths (models/recurrent.cpp:
// inference; models/attention_train.cpp: training). No LibTorch here.
#include <cstdint>

namespace exac::models {

// Softmax of n scores in place; masked entries (mask <= 0) get 0, as
// softmax over -inf does. mask nullptr: every entry counts.
void masked_softmax(float* v, const float* mask, int64_t n);

}  // namespace exac::models
