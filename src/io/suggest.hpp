#pragma once
// "Did you mean ...?" for a mistyped command or key: the nearest candidate by
// edit distance, when it is near enough to be a typo. No LibTorch.
#include <string>
#include <vector>

namespace exac::io {

// Levenshtein distance (insertions, deletions, substitutions).
size_t edit_distance(const std::string& a, const std::string& b);
// "; did you mean 'train'?" for the nearest candidate within max(2, |word| / 3) edits, else "".
std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace exac::io
