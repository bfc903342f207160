#pragma once
// One fan-out for every place that splits work over threads (training
// minibatches, mode comparison, saliency, t-SNE): plain C++, no LibTorch.
#include <cstdint>
#include <exception>
#include <thread>
#include <vector>

namespace exac {

// Where task 0 runs: on the calling thread (the default: the caller's
// per-thread settings, such as LibTorch's intra-op thread count, apply to
// it), or on a thread of its own like every other task.
enum class CallerThread { kRunsTaskZero, kWaits };

// Runs task(k) for k in [0, n) concurrently, waits for all of them, then
// rethrows the exception of the lowest k that threw (the others are dropped).
template <typename Task>
void run_parallel(int64_t n, const Task& task, CallerThread caller = CallerThread::kRunsTaskZero) {
  std::vector<std::exception_ptr> errors(static_cast<size_t>(n > 0 ? n : 0));
  auto guarded = [&](int64_t k) {
    try {
      task(k);
    } catch (...) {
      errors[static_cast<size_t>(k)] = std::current_exception();
    }
  };
  const int64_t first_thread = caller == CallerThread::kRunsTaskZero ? 1 : 0;
  std::vector<std::thread> threads;
  for (int64_t k = first_thread; k < n; ++k) threads.emplace_back(guarded, k);
  if (first_thread == 1 && n > 0) guarded(0);
  for (auto& t : threads) t.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace exac
