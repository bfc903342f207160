#pragma once
// The stop signals (SIGINT, SIGTERM) as exac takes them: blocked in every
// thread and taken by one thread of their own with sigwait, since a handler
// that ran on a thread inside LibTorch's or oneDNN's kernels corrupted the
// heap now and then (docs/reliability.md, "Stop signals"). The exac program
// (tools/signals.hpp) and exac.train (src/python/train.cpp) share these.
#include <pthread.h>

#include <csignal>

namespace exac {

// {SIGINT, SIGTERM}.
inline sigset_t stop_signal_set() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}

// Ends the process by `sig`'s default action, from the thread that took it
// out of the blocked set.
inline void end_by_default_action(int sig) {
  std::signal(sig, SIG_DFL);
  sigset_t one;
  sigemptyset(&one);
  sigaddset(&one, sig);
  pthread_sigmask(SIG_UNBLOCK, &one, nullptr);
  raise(sig);
}

}  // namespace exac
