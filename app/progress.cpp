#include "app/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace sluice::app {
namespace {

std::string clock(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const long s = std::lround(seconds);
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%ld:%02ld", s / 60, s % 60);
  return buf;
}

}  // namespace

Progress::Progress(Mode mode, std::ostream& out, int frames, double endTime)
    : mMode(mode),
      mOut(out),
      mFrames(frames),
      mEndTime(endTime),
      mStart(std::chrono::steady_clock::now()) {}

Progress::Mode Progress::modeForStderr(bool quiet) {
  if (quiet) return Mode::Quiet;
  return ::isatty(STDERR_FILENO) ? Mode::Bar : Mode::Lines;
}

void Progress::frameDone(int frame, double time, std::uint64_t steps) {
  if (mMode == Mode::Quiet) return;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - mStart).count();
  const double stepsPerSecond = elapsed > 0 ? steps / elapsed : 0.0;
  // Simulated time is what costs; frames are evenly spaced in it.
  const double eta = time > 0 ? elapsed * (mEndTime - time) / time : NAN;
  char stats[160];
  std::snprintf(stats, sizeof stats, "frame %d/%d  t = %.3f/%.3f s  %.0f steps/s  ETA %s",
                frame + 1, mFrames, time, mEndTime, stepsPerSecond, clock(eta).c_str());
  if (mMode == Mode::Lines) {
    mOut << "sluice: " << stats << '\n' << std::flush;
    return;
  }
  constexpr int kWidth = 24;
  const double fraction = mEndTime > 0 ? std::clamp(time / mEndTime, 0.0, 1.0) : 1.0;
  const int filled = static_cast<int>(std::lround(fraction * kWidth));
  std::string bar = "[" + std::string(filled, '#') + std::string(kWidth - filled, '.') + "] ";
  // \033[K clears what a longer previous line left behind.
  mOut << '\r' << bar << stats << "\033[K" << std::flush;
  mOpenLine = true;
}

void Progress::finish() {
  if (mOpenLine) mOut << '\n' << std::flush;
  mOpenLine = false;
}

}  // namespace sluice::app
