// The bad-scene corpus (tests/app/bad_scenes/) through the real sluice binary: for every file,
// `sluice check` and `sluice run` exit with the file's expected code (2 unless it says
// otherwise), print each of its expected messages on stderr as "sluice: error: " lines and
// nothing else there, and `run` creates no output folder. unit_scene checks the same corpus
// against the loader alone; this checks what a user sees.
//
// Corpus file annotations (comment lines at the top of each file):
//   // expect: TEXT        a message the file must produce (a substring of one stderr line)
//   // expect-count: N     exactly N messages (unit_scene only: the loader's list)
//   // expect-exit: N      the exit code, default 2
//   // expect-cli-only     the loader accepts the file; the check needs more than the scene's
//                          text (a referenced file, the memory of this machine), done by the CLI
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_util.h"

using namespace cli_test;

namespace {

struct Expectation {
  fs::path file;
  std::vector<std::string> messages;
  int exitCode = 2;
};

std::vector<Expectation> corpus() {
  std::vector<Expectation> out;
  for (const auto& entry : fs::directory_iterator(sourcePath("tests/app/bad_scenes"))) {
    if (entry.path().extension() != ".json") continue;
    Expectation e;
    e.file = entry.path();
    std::istringstream lines(readFile(entry.path()));
    std::string line;
    while (std::getline(lines, line)) {
      if (line.rfind("// expect: ", 0) == 0) e.messages.push_back(line.substr(11));
      if (line.rfind("// expect-exit: ", 0) == 0) e.exitCode = std::stoi(line.substr(16));
    }
    out.push_back(std::move(e));
  }
  return out;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line))
    if (!line.empty()) out.push_back(line);
  return out;
}

TEST(CliBadScenes, EveryCorpusFileGivesItsMessagesAndExitCode) {
  TempDir dir("bad_scene_corpus");
  const auto files = corpus();
  ASSERT_GE(files.size(), 30u);
  for (const Expectation& e : files) {
    SCOPED_TRACE(e.file.filename().string());
    ASSERT_FALSE(e.messages.empty()) << "corpus file without an expect line";
    for (const std::string command : {"check", "run"}) {
      SCOPED_TRACE(command);
      const fs::path out = dir.path() / "out";
      const std::string args =
          command + " " + quote(e.file.string()) + (command == "run" ? " -o out --quiet" : "");
      const Result r = runSluice(args, dir.path());
      EXPECT_EQ(r.code, e.exitCode) << r.err;
      const auto errLines = lines(r.err);
      EXPECT_FALSE(errLines.empty());
      for (const auto& l : errLines)
        EXPECT_EQ(l.rfind("sluice: error: ", 0), 0u) << "stray stderr line: " << l;
      for (const auto& m : e.messages) {
        bool found = false;
        for (const auto& l : errLines)
          found = found || l.find(m) != std::string::npos;
        EXPECT_TRUE(found) << "missing: " << m << "\ngot:\n" << r.err;
      }
      EXPECT_FALSE(fs::exists(out)) << "a refused scene must not create the output folder";
      fs::remove_all(out);
    }
  }
}

// The memory guard through the CLI with a lowered RLIMIT_AS (`ulimit -v`, in the child shell
// only): a 3D scene of 3.4 million particles (about 3 GiB) is refused by check and run with the
// estimate and the limit that decided it, and `sluice check` of a small scene prints the
// estimate beside the solver's own count.
TEST(CliBadScenes, MemoryGuardFollowsUlimitV) {
  TempDir dir("memory_guard");
  {
    std::ofstream f(dir.path() / "big.json");
    f << R"({ "dimension": 3, "container": { "min": [0, 0, 0], "max": [1.5, 1.5, 1.5] },
  "fluid": [ { "min": [0, 0, 0], "max": [1.5, 1.5, 1.5] } ], "solver": { "spacing": 0.01 } })";
  }
  for (const std::string command : {"check big.json", "run big.json -o out --quiet"}) {
    SCOPED_TRACE(command);
    const std::string shell = "cd " + quote(dir.path().string()) + " && ulimit -v 1000000 && " +
                              quote(SLUICE_EXE) + " " + command + " >out.txt 2>err.txt";
    const int status = std::system(("sh -c " + quote(shell)).c_str());
    ASSERT_TRUE(WIFEXITED(status));
    const std::string err = readFile(dir.path() / "err.txt");
    EXPECT_EQ(WEXITSTATUS(status), 2) << err;
    EXPECT_EQ(err.rfind("sluice: error: big.json: the run would need about ", 0), 0u) << err;
    EXPECT_NE(err.find("3375000 fluid particles x 800 B"), std::string::npos) << err;
    EXPECT_NE(err.find("(RLIMIT_AS (ulimit -v))"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(dir.path() / "out"));
  }
  const Result r = runSluice("check " + quote(sourcePath("scenes/test/tiny_3d.json")), dir.path());
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("memory estimate (before allocating): about "), std::string::npos) << r.out;
}

}  // namespace
