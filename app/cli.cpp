#include "app/cli.h"

#include <CLI/CLI.hpp>
#include <exception>
#include <new>
#include <sstream>
#include <string>

#include "app/run.h"
#include "app/scene.h"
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
      "Exit codes: 0 success, 1 other failure, 2 bad input (scene, arguments, output folder), "
      "3 numerical failure.");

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
  run->footer("Writes DIR/frames/frame_00000.png ... and DIR/run.json.");

  std::string checkPath;
  CLI::App* check = app.add_subcommand(
      "check", "Validate the scene and print what a run would do (runs no step).");
  check->add_option("SCENE", checkPath, "Scene file (JSON with comments)")->required();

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
      runScene(scene, options, out, err);
      return kExitOk;
    }
  } catch (const InputError& e) {
    for (const auto& m : e.messages())
      printError(err, m);
    return kExitBadInput;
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
