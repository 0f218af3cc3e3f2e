// Output folder rules and the stage plan, without running the binary.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "app/output.h"
#include "app/run.h"
#include "app/scene.h"
#include "common/errors.h"

namespace fs = std::filesystem;
using sluice::InputError;
using namespace sluice::app;

namespace {

class Folder : public ::testing::Test {
 protected:
  void SetUp() override {
    mDir = fs::temp_directory_path() /
           ("sluice_unit_output_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(mDir);
    fs::create_directories(mDir);
  }
  void TearDown() override { fs::remove_all(mDir); }
  fs::path mDir;
};

std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int entriesIn(const fs::path& dir) {
  int n = 0;
  for (auto it = fs::directory_iterator(dir); it != fs::directory_iterator(); ++it)
    ++n;
  return n;
}

Scene sceneFrom(const std::string& text) {
  return parseScene(text, "s.json", "s.json");
}

const char* kScene3d = R"({"dimension": 3, "container": {"min": [0,0,0], "max": [1,1,1]},
  "fluid": [{"min": [0,0,0], "max": [0.5,0.5,0.5]}], "solver": {"spacing": 0.05}})";

}  // namespace

TEST_F(Folder, AtomicWriteReplacesContentAndLeavesNoTemporary) {
  writeFileAtomic(mDir / "a.txt", "first");
  writeFileAtomic(mDir / "a.txt", "second, longer");
  EXPECT_EQ(readText(mDir / "a.txt"), "second, longer");
  EXPECT_EQ(entriesIn(mDir), 1) << "a temporary file was left behind";
}

TEST_F(Folder, AtomicWriteIntoMissingFolderThrowsInputError) {
  EXPECT_THROW(writeFileAtomic(mDir / "nope" / "a.txt", "x"), InputError);
}

TEST_F(Folder, EarlierRunDetection) {
  EXPECT_TRUE(earlierRunFiles(mDir).empty());
  fs::create_directories(mDir / "frames");
  EXPECT_TRUE(earlierRunFiles(mDir).empty()) << "an empty frames/ is not a run";
  std::ofstream(mDir / "frames" / "frame_00000.png") << "x";
  EXPECT_EQ(earlierRunFiles(mDir), std::vector<std::string>{"frames/"});
  std::ofstream(mDir / "run.json") << "{}";
  EXPECT_EQ(earlierRunFiles(mDir), (std::vector<std::string>{"run.json", "frames/"}));
}

TEST_F(Folder, PrepareRefusesAnEarlierRunAndMentionsOverwrite) {
  std::ofstream(mDir / "run.json") << "old";
  try {
    prepareOutputFolder(mDir, /*overwrite=*/false, /*frames=*/true);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--overwrite"), std::string::npos) << e.what();
  }
  EXPECT_EQ(readText(mDir / "run.json"), "old");
  EXPECT_FALSE(fs::exists(mDir / "frames"));
}

TEST_F(Folder, OverwriteRemovesOnlyWhatARunWrites) {
  fs::create_directories(mDir / "frames");
  std::ofstream(mDir / "frames" / "frame_00042.png") << "stale";
  std::ofstream(mDir / "run.json") << "old";
  std::ofstream(mDir / "last_good_state.csv") << "old";
  std::ofstream(mDir / "notes.txt") << "keep";
  prepareOutputFolder(mDir, /*overwrite=*/true, /*frames=*/true);
  EXPECT_TRUE(fs::is_directory(mDir / "frames"));
  EXPECT_TRUE(fs::is_empty(mDir / "frames"));
  EXPECT_FALSE(fs::exists(mDir / "run.json"));
  EXPECT_FALSE(fs::exists(mDir / "last_good_state.csv"));
  EXPECT_EQ(readText(mDir / "notes.txt"), "keep");
}

TEST_F(Folder, PrepareCreatesNestedFoldersAndRejectsAFile) {
  prepareOutputFolder(mDir / "a" / "b", false, /*frames=*/false);
  EXPECT_TRUE(fs::is_directory(mDir / "a" / "b"));
  EXPECT_FALSE(fs::exists(mDir / "a" / "b" / "frames"));
  EXPECT_EQ(entriesIn(mDir / "a" / "b"), 0) << "the write probe was left behind";
  std::ofstream(mDir / "file") << "x";
  EXPECT_THROW(prepareOutputFolder(mDir / "file", false, true), InputError);
  EXPECT_THROW(prepareOutputFolder(mDir / "file" / "sub", false, true), InputError);
}

TEST(StagePlan, OnlyTheStagesAnOutputNeeds) {
  const Scene s3 = sceneFrom(kScene3d);
  EXPECT_EQ(planStages(s3).names(),
            (std::vector<std::string>{"simulate", "surface", "render", "write"}));

  std::string noFrames = kScene3d;
  noFrames.insert(noFrames.size() - 1, R"(, "output": {"frames": false})");
  EXPECT_EQ(planStages(sceneFrom(noFrames)).names(), std::vector<std::string>{"simulate"});

  const Scene s2 = sceneFrom(R"({"dimension": 2, "container": {"min": [0,0], "max": [1,1]},
    "fluid": [{"min": [0,0], "max": [0.5,0.5]}], "solver": {"spacing": 0.05}})");
  EXPECT_EQ(planStages(s2).names(), (std::vector<std::string>{"simulate", "render", "write"}));
  EXPECT_EQ(defaultOutputDir(s2), fs::path("out") / "s");
}
