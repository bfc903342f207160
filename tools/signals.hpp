#pragma once
// exac's stop signals (SIGINT, SIGTERM) and the child processes it spawns.
#include <spawn.h>

#include <atomic>

namespace exac::tools {

// Stop signals. main() calls start_stop_signal_thread() before anything
// else: SIGINT and SIGTERM are then blocked in every thread, and one thread
// of their own takes them with sigwait. A signal handler that ran on a
// thread inside LibTorch's or oneDNN's kernels corrupted the heap in 2 of 29
// Ctrl-Cs of `exac train` (glibc then aborted, with no latest.pt
// written; docs/reliability.md). A command that stops cleanly calls
// install_stop_handlers(), whose flag the signal thread sets; elsewhere the
// signal ends exac by its default action, as before.
void start_stop_signal_thread();
const std::atomic<bool>& install_stop_handlers();
int stop_signal();  // the signal that set the flag (0: none)

// posix_spawn attributes that start a child with no signal blocked (not
// exac's mask, in which the stop signals are blocked).
class SpawnAttributes {
 public:
  SpawnAttributes();
  ~SpawnAttributes();
  SpawnAttributes(const SpawnAttributes&) = delete;
  SpawnAttributes& operator=(const SpawnAttributes&) = delete;
  const posix_spawnattr_t* get() const { return &attr_; }

 private:
  posix_spawnattr_t attr_;
};

}  // namespace exac::tools
