// The sluice binary on bad input: every case exits 2 (bad input) with a clear one-line-per-
// problem message on stderr, and nothing an earlier run wrote is touched.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_util.h"
#include "common/version.h"

using namespace cli_test;

namespace {

/// Every non-empty line of stderr must be a "sluice: error: " line.
void expectErrorLines(const std::string& err) {
  std::istringstream lines(err);
  std::string line;
  int count = 0;
  while (std::getline(lines, line)) {
    if (line.empty()) continue;
    ++count;
    EXPECT_EQ(line.rfind("sluice: error: ", 0), 0u) << "stray stderr line: " << line;
  }
  EXPECT_GE(count, 1) << "no error message";
}

const std::string kTiny2d = sourcePath("scenes/test/tiny_2d.json");

}  // namespace

TEST(CliErrors, MissingSceneExits2AndNamesThePath) {
  TempDir dir("missing");
  for (const std::string cmd : {"run", "check"}) {
    const std::string missing = (dir.path() / "no_such_scene.json").string();
    const Result r = runSluice(cmd + " " + quote(missing), dir.path());
    EXPECT_EQ(r.code, 2) << cmd;
    EXPECT_NE(r.err.find(missing), std::string::npos) << r.err;
    expectErrorLines(r.err);
  }
  EXPECT_FALSE(fs::exists(dir.path() / "out")) << "a failed load must not create the output folder";
}

TEST(CliErrors, SceneIsADirectoryExits2) {
  TempDir dir("scene_dir");
  const Result r = runSluice("check " + quote(dir.path().string()), dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("directory"), std::string::npos) << r.err;
}

TEST(CliErrors, BadSceneExits2WithTheJsonPath) {
  TempDir dir("bad_scene");
  const std::string scene = quote(sourcePath("tests/app/bad_scenes/vector_length.json"));
  const std::string expected =
      "sluice: error: vector_length.json: /fluid/0/max: expected 3 numbers, got 2\n";
  const Result c = runSluice("check " + scene, dir.path());
  EXPECT_EQ(c.code, 2);
  EXPECT_EQ(c.err, expected);
  const Result r = runSluice("run " + scene + " -o outdir", dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, expected);
  EXPECT_FALSE(fs::exists(dir.path() / "outdir")) << "a bad scene must not create the folder";
}

TEST(CliErrors, AllErrorsOfAFileAreReportedOnePerLine) {
  TempDir dir("many");
  const Result r =
      runSluice("check " + quote(sourcePath("tests/app/bad_scenes/many_errors.json")), dir.path());
  EXPECT_EQ(r.code, 2);
  expectErrorLines(r.err);
  for (const char* path :
       {"/dimension:", "/physics/rest_densty:", "/time/end:", "/solver/kernel:", "/output/height:"})
    EXPECT_NE(r.err.find(std::string("many_errors.json: ") + path), std::string::npos)
        << path << " missing from:\n"
        << r.err;
}

TEST(CliErrors, SyntaxErrorNamesLineAndColumn) {
  TempDir dir("syntax");
  const Result r =
      runSluice("check " + quote(sourcePath("tests/app/bad_scenes/syntax_error.json")), dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("syntax_error.json: line 6, column 9: syntax error"), std::string::npos)
      << r.err;
}

TEST(CliErrors, BadArgumentsExit2) {
  TempDir dir("args");
  const std::vector<std::string> cases = {
      "",                                        // no subcommand
      "frobnicate",                              // unknown subcommand
      "run",                                     // SCENE missing
      "run " + quote(kTiny2d) + " --bogus",      // unknown option
      "run " + quote(kTiny2d) + " --threads 0",  // out of range
      "run " + quote(kTiny2d) + " --threads many",
      "run " + quote(kTiny2d) + " -o",  // option without its value
      "check " + quote(kTiny2d) + " extra.json",
  };
  for (const auto& args : cases) {
    const Result r = runSluice(args, dir.path());
    EXPECT_EQ(r.code, 2) << "sluice " << args << "\n" << r.err;
    expectErrorLines(r.err);
  }
  EXPECT_FALSE(fs::exists(dir.path() / "out"));
}

TEST(CliErrors, VersionPrintsTheVersion) {
  TempDir dir("version");
  const Result r = runSluice("--version", dir.path());
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.out, std::string("sluice ") + sluice::kVersion + "\n");
  EXPECT_TRUE(r.err.empty()) << r.err;
}

TEST(CliErrors, HelpOnEverySubcommandExits0) {
  TempDir dir("help");
  struct Case {
    std::string args;
    std::vector<std::string> mentions;
  };
  const std::vector<Case> cases = {
      {"--help", {"Usage: sluice", "run", "check", "--version", "Exit codes"}},
      {"run --help",
       {"Usage: sluice run", "SCENE", "-o,--output", "--threads", "--overwrite", "--quiet"}},
      {"check --help", {"Usage: sluice check", "SCENE"}},
      {"run -h", {"Usage: sluice run"}},
  };
  for (const auto& c : cases) {
    const Result r = runSluice(c.args, dir.path());
    EXPECT_EQ(r.code, 0) << c.args << "\n" << r.err;
    for (const auto& m : c.mentions)
      EXPECT_NE(r.out.find(m), std::string::npos) << c.args << ": no '" << m << "' in\n" << r.out;
  }
}

TEST(CliErrors, EarlierRunIsRefusedAndLeftUntouched) {
  TempDir dir("earlier");
  const fs::path out = dir.path() / "result";
  fs::create_directories(out / "frames");
  {
    std::ofstream(out / "run.json") << "{\"status\": \"ok\", \"earlier\": true}\n";
    std::ofstream(out / "frames" / "frame_00000.png") << "old frame";
  }
  // Age the files so a rewrite would show in the modification time even within one second.
  const auto past = fs::file_time_type::clock::now() - std::chrono::hours(24);
  fs::last_write_time(out / "run.json", past);
  fs::last_write_time(out / "frames" / "frame_00000.png", past);

  const Result r = runSluice("run " + quote(kTiny2d) + " -o " + quote(out.string()), dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--overwrite"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(out.string()), std::string::npos) << r.err;
  expectErrorLines(r.err);

  EXPECT_EQ(readFile(out / "run.json"), "{\"status\": \"ok\", \"earlier\": true}\n");
  EXPECT_EQ(readFile(out / "frames" / "frame_00000.png"), "old frame");
  EXPECT_EQ(fs::last_write_time(out / "run.json"), past);
  EXPECT_EQ(fs::last_write_time(out / "frames" / "frame_00000.png"), past);
  int entries = 0;
  for (const auto& e : fs::recursive_directory_iterator(out))
    entries += e.is_regular_file();
  EXPECT_EQ(entries, 2) << "the refused run wrote files";
}

TEST(CliErrors, FramesWithoutRunJsonAlsoCountAsAnEarlierRun) {
  TempDir dir("earlier_frames");
  const fs::path out = dir.path() / "result";
  fs::create_directories(out / "frames");
  std::ofstream(out / "frames" / "frame_00007.png") << "old";
  const Result r = runSluice("run " + quote(kTiny2d) + " -o " + quote(out.string()), dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--overwrite"), std::string::npos) << r.err;
  EXPECT_EQ(readFile(out / "frames" / "frame_00007.png"), "old");
}

TEST(CliErrors, UnwritableOutputFolderExits2WithOneLine) {
  TempDir dir("unwritable");
  // A regular file where a folder should be: fails for every user, root included.
  std::ofstream(dir.path() / "plain_file") << "x";
  const std::vector<fs::path> targets = {dir.path() / "plain_file",
                                         dir.path() / "plain_file" / "sub"};
  for (const auto& target : targets) {
    const Result r =
        runSluice("run " + quote(kTiny2d) + " -o " + quote(target.string()), dir.path());
    EXPECT_EQ(r.code, 2) << target;
    EXPECT_NE(r.err.find(target.string()), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    expectErrorLines(r.err);
  }
  if (::geteuid() != 0) {  // permission bits do not stop root
    const fs::path locked = dir.path() / "locked";
    fs::create_directories(locked);
    fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
    const Result r =
        runSluice("run " + quote(kTiny2d) + " -o " + quote((locked / "o").string()), dir.path());
    EXPECT_EQ(r.code, 2);
    expectErrorLines(r.err);
    fs::permissions(locked, fs::perms::owner_all);
  }
}
