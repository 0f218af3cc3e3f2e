#pragma once
/// @file
/// The two things the CLI does with a scene: check it (plan, no step) and run it (simulate,
/// reconstruct, render, write), plus the stage plan both share.

#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include "app/scene.h"
#include "app/views.h"

namespace sluice::app {

/// Which stages a run executes. A stage no output asks for is never run (output.frames =
/// false: no surface, no GL context; 2D: discs, no surface).
struct StagePlan {
  bool simulate = true;
  bool surface = false;    ///< 3D surface reconstruction
  bool render = false;     ///< OSMesa rendering
  bool write = false;      ///< PNG frames
  bool particles = false;  ///< the particle view (DIR/frames_particles/)
  bool video = false;      ///< MP4 encoding with ffmpeg
  bool probes = false;     ///< probe samples (DIR/probes/)
  bool exports = false;    ///< particle exports per frame (DIR/particles/)

  /// "simulate", "surface", "render", "write" for the stages that run.
  std::vector<std::string> names() const;
};

/// `video`: --video was given (the scene's /output/video asks for it too).
StagePlan planStages(const Scene& scene, bool video = false);

/// out/<scene name>, relative to the working directory.
std::filesystem::path defaultOutputDir(const Scene& scene);

struct RunOptions {
  std::filesystem::path outputDir;  ///< DIR
  int threads = 0;                  ///< 0: all cores
  bool overwrite = false;           ///< replace an earlier run in DIR
  bool quiet = false;               ///< only errors
  FrameRange frames;                ///< --frames A:B: global indices rendered (all by default)
  bool video = false;               ///< --video: encode DIR/video.mp4 (needs ffmpeg)
};

/// Creates the simulation (no step) and prints what a run would do to `out`.
/// Throws InputError when the solver rejects the parameters.
void checkScene(const Scene& scene, const std::filesystem::path& outputDir, std::ostream& out);

/// Runs the scene into options.outputDir: frames/frame_NNNNN.png (and frames_particles/ for
/// the particle view, video.mp4 with --video) and run.json. With a frame range the simulation
/// still starts at t = 0, frames before A are simulated but not rendered, the run stops at
/// frame B, and file names keep the global frame number. The folder is
/// prepared first (an earlier run is refused without --overwrite: InputError, nothing written).
/// On a failure after that, run.json is still written with the status and the error (and, for a
/// NumericalError, last_good_state.csv), then the exception is rethrown for the CLI to map to
/// its exit code. Progress goes to `log` (stderr), the summary to `out`.
void runScene(const Scene& scene, const RunOptions& options, std::ostream& out, std::ostream& log);

}  // namespace sluice::app
