#include "app/cli.h"

#include <CLI/CLI.hpp>
#include <exception>
#include <new>
#include <sstream>
#include <string>

#include "app/diff.h"
#include "app/run.h"
#include "app/scene.h"
#include "app/views.h"
#include "common/errors.h"
#include "common/version.h"

namespace sluice::app {
namespace {

/// One "sluice: error: ..." line per line of the message.
void printError(std::ostream& err, const std::string& message) {
  std::istringstream lines(message);
  std::string line;
  bool any = false;
  while (std::getline(lines, line)) {
    err << "sluice: error: " << line << '\n';
    any = true;
  }
  if (!any) err << "sluice: error: (no message)\n";
}

}  // namespace

int runCli(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app{
      "Sluice: a JSON scene in, a weakly-compressible SPH simulation, a rendered PNG "
      "sequence out.",
      "sluice"};
  app.set_version_flag("--version", std::string("sluice ") + kVersion);
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 success, 1 other failure, 2 bad input (scene, arguments, output folder, "
      "cache) or an unwritable or full disk, 3 numerical failure, 130/143 stopped by "
      "SIGINT/SIGTERM after writing a checkpoint.");

  std::string scenePath;
  std::string outputDir;
  int threads = 0;
  bool overwrite = false;
  bool quiet = false;

  CLI::App* run = app.add_subcommand(
      "run", "Simulate the scene, reconstruct the surface, render and write the frames.");
  run->add_option("SCENE", scenePath, "Scene file (JSON with comments)")->required();
  run->add_option("-o,--output", outputDir, "Output folder (default: out/<scene name>/)");
  run->add_option("--threads", threads, "Worker threads for every stage (default: all cores)")
      ->check(CLI::Range(1, 4096));
  run->add_flag("--overwrite", overwrite,
                "Replace an earlier run in the output folder (its frames are removed first)");
  run->add_flag("-q,--quiet", quiet, "Print only errors");
  std::string frameRange;
  run->add_option("--frames", frameRange,
                  "Render only frames A to B (inclusive; A:, :B and N work too). Frames keep "
                  "their global numbers; the simulation still starts at t = 0");
  bool video = false;
  run->add_flag("--video", video,
                "Also encode the frames to DIR/video.mp4 (and DIR/video_particles.mp4) with "
                "ffmpeg, which must be installed");
  bool resume = false;
  auto* resumeOpt = run->add_flag(
      "--resume", resume,
      "Continue an interrupted run in DIR from its newest checkpoint (DIR/cache/); the frames "
      "come out as an uninterrupted run's");
  int checkpointEvery = -1;
  run->add_option("--checkpoint-every", checkpointEvery,
                  "Write a restart checkpoint every N frames (0: never; default: the scene's "
                  "/output/checkpoint_every, 10)")
      ->check(CLI::Range(0, 100000));
  resumeOpt->excludes(run->get_option("--frames"));
  resumeOpt->excludes(run->get_option("--overwrite"));
  run->footer(
      "Writes DIR/frames/frame_00000.png ... (DIR/frames_particles/ for the particle view), "
      "DIR/cache/ (each frame's particles, checkpoints) and DIR/run.json. SIGINT or SIGTERM "
      "finishes the frame in progress, writes a checkpoint and exits with 130 or 143; a second "
      "signal aborts at once.");

  std::string renderDir, renderScene, renderOut, renderFrames;
  bool renderOverwrite = false, renderQuiet = false, renderVideo = false;
  int renderThreads = 0;
  CLI::App* renderCmd = app.add_subcommand(
      "render",
      "Re-render a run's frames from its cache (DIR/cache/) without simulating, e.g. after "
      "changing the camera, lights, materials, render or surface settings.");
  renderCmd->add_option("DIR", renderDir, "Folder of an earlier sluice run")->required();
  renderCmd->add_option("--scene", renderScene,
                        "Scene with the new look (default: the run's own copy, "
                        "DIR/cache/scene.json); its physics must be the run's");
  renderCmd->add_option("-o,--output", renderOut,
                        "Output folder (default: DIR/renders/<scene name>/)");
  renderCmd->add_option("--frames", renderFrames, "Render only frames A to B of the cache");
  renderCmd->add_option("--threads", renderThreads, "Worker threads (default: all cores)")
      ->check(CLI::Range(1, 4096));
  renderCmd->add_flag("--overwrite", renderOverwrite,
                      "Replace an earlier render in the output folder");
  renderCmd->add_flag("--video", renderVideo, "Also encode the frames with ffmpeg");
  renderCmd->add_flag("-q,--quiet", renderQuiet, "Print only errors");
  renderCmd->footer(
      "Refuses (exit 2, naming the differing keys) when the scene's simulation part (every key "
      "but name, output, camera, light, material, surface, render, particles) differs from the "
      "run's. Never writes into DIR's own frames.");

  std::string checkPath;
  CLI::App* check = app.add_subcommand(
      "check", "Validate the scene and print what a run would do (runs no step).");
  check->add_option("SCENE", checkPath, "Scene file (JSON with comments)")->required();

  DiffOptions diff;
  std::string diffOut;
  CLI::App* diffCmd = app.add_subcommand(
      "diff", "Compare two PNG images or two folders of frames (matching file names).");
  diffCmd->add_option("A", diff.a, "Image or folder")->required();
  diffCmd->add_option("B", diff.b, "Image or folder")->required();
  diffCmd
      ->add_option("--threshold", diff.threshold,
                   "A pixel is over when a channel differs by more than T levels (0-255; "
                   "default 0)")
      ->check(CLI::Range(0, 255));
  diffCmd
      ->add_option("--max-fraction", diff.maxFraction,
                   "Largest fraction of pixels over the threshold an image may have and still "
                   "match (0-1; default 0)")
      ->check(CLI::Range(0.0, 1.0));
  diffCmd->add_option("--out", diffOut,
                      "Heat map: a PNG file (two files), or a folder receiving one per frame "
                      "out of tolerance (two folders)");
  diffCmd->add_flag("-q,--quiet", diff.quiet, "Print only the verdict");
  diffCmd->footer(
      "Prints per image: maximum channel difference, pixels over the threshold, mean difference, "
      "PSNR and SSIM (11x11 Gaussian window on luma). Exit 0 when every image is within "
      "tolerance, 1 when one is not (or differs in size, or is missing from a folder), 2 for bad "
      "input.");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) {  // --help, --version
      std::ostringstream ignoredErr;
      app.exit(e, out, ignoredErr);
      return kExitOk;
    }
    std::string usage = "sluice --help";
    if (*run) usage = "sluice run --help";
    if (*check) usage = "sluice check --help";
    if (*diffCmd) usage = "sluice diff --help";
    if (*renderCmd) usage = "sluice render --help";
    printError(err, std::string(e.what()) + " (see '" + usage + "')");
    return kExitBadInput;
  }

  try {
    if (*check) {
      const Scene scene = loadScene(checkPath);
      checkScene(scene, defaultOutputDir(scene), out);
      return kExitOk;
    }
    if (*run) {
      const Scene scene = loadScene(scenePath);
      RunOptions options;
      options.outputDir =
          outputDir.empty() ? defaultOutputDir(scene) : std::filesystem::path(outputDir);
      options.threads = threads;
      options.overwrite = overwrite;
      options.quiet = quiet;
      if (!frameRange.empty()) options.frames = parseFrameRange(frameRange);
      options.video = video;
      options.resume = resume;
      options.checkpointEvery = checkpointEvery;
      options.handleSignals = true;
      runScene(scene, options, out, err);
      return kExitOk;
    }
    if (*renderCmd) {
      const std::filesystem::path runDir(renderDir);
      std::error_code ec;
      if (!std::filesystem::is_directory(runDir / "cache", ec))
        throw InputError("sluice render: " + runDir.string() +
                         " holds no cache/ folder (not a sluice run folder, or a run with "
                         "/output/cache false)");
      const Scene scene =
          renderScene.empty() ? loadScene(runDir / "cache" / "scene.json") : loadScene(renderScene);
      RunOptions options;
      options.fromRun = runDir;
      options.outputDir =
          renderOut.empty() ? runDir / "renders" / scene.name : std::filesystem::path(renderOut);
      options.threads = renderThreads;
      options.overwrite = renderOverwrite;
      options.quiet = renderQuiet;
      if (!renderFrames.empty()) options.frames = parseFrameRange(renderFrames);
      options.video = renderVideo;
      options.handleSignals = true;
      runScene(scene, options, out, err);
      return kExitOk;
    }
    if (*diffCmd) {
      if (!diffOut.empty()) diff.out = diffOut;
      return runDiff(diff, out);
    }
  } catch (const InputError& e) {
    for (const auto& m : e.messages())
      printError(err, m);
    return kExitBadInput;
  } catch (const RunInterrupted& e) {
    printError(err, e.what());
    return 128 + e.signal();
  } catch (const NumericalError& e) {
    printError(err, std::string("numerical failure: ") + e.what());
    return kExitNumerical;
  } catch (const std::bad_alloc&) {
    printError(err, "out of memory");
    return kExitFailure;
  } catch (const std::exception& e) {
    printError(err, e.what());
    return kExitFailure;
  }
  printError(err, "no command given");
  return kExitBadInput;
}

}  // namespace sluice::app
