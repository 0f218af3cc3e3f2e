#pragma once
/// @file
/// SIGINT and SIGTERM during a run: the first one asks the run to stop after the frame in
/// progress (it writes that frame, a checkpoint and run.json, then exits with 128 + the signal
/// number); a second one aborts at once with the signal's default action.

#include <csignal>

namespace sluice::app {

/// While an InterruptGuard lives, SIGINT and SIGTERM only record that they came (and say so on
/// stderr). The previous handlers come back when it is destroyed. One at a time per process:
/// signal dispositions are process-wide.
class InterruptGuard {
 public:
  InterruptGuard();
  ~InterruptGuard();
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

  /// The first signal received (SIGINT or SIGTERM), 0 while none.
  int signal() const;

 private:
  struct sigaction mPreviousInt {};
  struct sigaction mPreviousTerm {};
};

}  // namespace sluice::app
