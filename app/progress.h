#pragma once
/// @file
/// Progress of a run on stderr: a single redrawn line on a terminal, plain lines otherwise,
/// nothing with --quiet.

#include <chrono>
#include <cstdint>
#include <ostream>

namespace sluice::app {

class Progress {
 public:
  enum class Mode {
    Quiet,  ///< print nothing
    Lines,  ///< one plain line per output frame (logs, pipes, CI)
    Bar     ///< one line redrawn with '\r' (terminals)
  };

  /// `frames` output frames up to simulated time `endTime` (s).
  Progress(Mode mode, std::ostream& out, int frames, double endTime);

  /// Mode for stderr: Bar when it is a terminal, else Lines; Quiet when `quiet`.
  static Mode modeForStderr(bool quiet);

  /// Call after output frame `frame` (0-based) is done, at simulated time `time` after `steps`
  /// solver steps.
  void frameDone(int frame, double time, std::uint64_t steps);

  /// Ends the bar's line.
  void finish();

 private:
  Mode mMode;
  std::ostream& mOut;
  int mFrames;
  double mEndTime;
  std::chrono::steady_clock::time_point mStart;
  bool mOpenLine = false;
};

}  // namespace sluice::app
