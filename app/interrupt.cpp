#include "app/interrupt.h"

#include <unistd.h>

#include <csignal>

namespace sluice::app {
namespace {

// A signal handler can reach nothing but a static of type volatile sig_atomic_t (C++20
// [support.signal]): this is the one piece of process-wide mutable state in Sluice, and only
// InterruptGuard touches it.
volatile std::sig_atomic_t gSignal = 0;

extern "C" void onSignal(int sig) {
  if (gSignal != 0) {
    // Second signal: the user means it. Default action (terminate) right now.
    std::signal(sig, SIG_DFL);
    std::raise(sig);
    return;
  }
  gSignal = sig;
  static const char kMessage[] =
      "\nsluice: interrupted: finishing the frame in progress, then writing a checkpoint "
      "(signal again to abort now)\n";
  // write() is async-signal-safe; iostreams are not.
  [[maybe_unused]] const ssize_t n = ::write(STDERR_FILENO, kMessage, sizeof kMessage - 1);
}

}  // namespace

InterruptGuard::InterruptGuard() {
  gSignal = 0;
  struct sigaction action {};
  action.sa_handler = onSignal;
  sigemptyset(&action.sa_mask);
  // SA_RESTART: a write interrupted by the signal carries on instead of failing with EINTR.
  action.sa_flags = SA_RESTART;
  sigaction(SIGINT, &action, &mPreviousInt);
  sigaction(SIGTERM, &action, &mPreviousTerm);
}

InterruptGuard::~InterruptGuard() {
  sigaction(SIGINT, &mPreviousInt, nullptr);
  sigaction(SIGTERM, &mPreviousTerm, nullptr);
}

int InterruptGuard::signal() const {
  return gSignal;
}

}  // namespace sluice::app
