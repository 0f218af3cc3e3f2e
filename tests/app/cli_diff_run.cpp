// `sluice run` options of the renderer, checked with `sluice diff`: --frames A:B gives the same
// frames as a full run under their global numbers; frames are byte-identical across thread
// counts; the particle view is written beside the frames; --video without ffmpeg is refused
// before anything runs, and with ffmpeg (when installed) writes an MP4.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "app/video.h"
#include "cli_util.h"

namespace {

using cli_test::quote;
using cli_test::runSluice;
using cli_test::sourcePath;
using cli_test::TempDir;
namespace fs = std::filesystem;

const std::string kScene = quote(sourcePath("scenes/test/golden_2d.json"));

TEST(CliRenderOptions, FrameRangeKeepsGlobalNumbersAndMatchesAFullRun) {
  TempDir dir("frames_range");
  ASSERT_EQ(runSluice("run " + kScene + " -o full -q", dir.path()).code, 0);
  const auto r = runSluice("run " + kScene + " -o part -q --frames 1:2", dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "part" / "frames" / "frame_00000.png"));
  for (const char* view : {"frames", "frames_particles"}) {
    for (const char* f : {"frame_00001.png", "frame_00002.png"}) {
      const std::string a = std::string("full/") + view + "/" + f;
      const std::string b = std::string("part/") + view + "/" + f;
      const auto d = runSluice("diff " + a + " " + b, dir.path());
      EXPECT_EQ(d.code, 0) << a << ": " << d.out << d.err;
    }
  }
  const auto j = nlohmann::json::parse(cli_test::readFile(dir.path() / "part" / "run.json"));
  EXPECT_EQ(j["frame_range"], nlohmann::json::array({1, 2}));
  EXPECT_EQ(j["frames_written"], 2);
  EXPECT_EQ(j["views"], nlohmann::json::array({"discs", "particles"}));
  // A range outside the scene (frames 0..2) and a malformed one are bad input.
  for (const char* bad : {"--frames 3:5", "--frames 2:1", "--frames x", "--frames :"}) {
    const auto e = runSluice("run " + kScene + " -o bad -q " + bad, dir.path());
    EXPECT_EQ(e.code, 2) << bad << e.err;
    EXPECT_FALSE(fs::exists(dir.path() / "bad" / "run.json")) << bad;
  }
}

TEST(CliRenderOptions, FramesAreIdenticalAcrossThreadCounts) {
  TempDir dir("threads");
  const std::string scene3d = quote(sourcePath("scenes/test/golden_3d.json"));
  ASSERT_EQ(runSluice("run " + scene3d + " -o t1 -q --threads 1", dir.path()).code, 0);
  ASSERT_EQ(runSluice("run " + scene3d + " -o t2 -q --threads 2", dir.path()).code, 0);
  for (const char* view : {"frames", "frames_particles"}) {
    const auto d = runSluice(std::string("diff t1/") + view + " t2/" + view, dir.path());
    EXPECT_EQ(d.code, 0) << view << ": " << d.out;
  }
  const auto j = nlohmann::json::parse(cli_test::readFile(dir.path() / "t1" / "run.json"));
  EXPECT_NE(j["renderer"].get<std::string>().find("OpenGL"), std::string::npos);
}

TEST(CliRenderOptions, VideoWithoutFfmpegIsRefusedBeforeTheRun) {
  TempDir dir("video_missing");
  fs::create_directories(dir.path() / "emptybin");
  const fs::path outFile = dir.path() / "err.txt";
  // PATH without ffmpeg (sluice itself is called by its absolute path).
  const std::string command = "cd " + quote(dir.path().string()) +
                              " && PATH=" + quote((dir.path() / "emptybin").string()) + " " +
                              quote(SLUICE_EXE) + " run " + kScene + " -o out -q --video 2>" +
                              quote(outFile.string());
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  const std::string err = cli_test::readFile(outFile);
  EXPECT_NE(err.find("needs ffmpeg, which is not installed"), std::string::npos) << err;
  EXPECT_NE(err.find("apt-get install ffmpeg"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir.path() / "out" / "run.json"));
  EXPECT_FALSE(sluice::app::findExecutable("ffmpeg", (dir.path() / "emptybin").string()));
}

TEST(CliRenderOptions, VideoIsEncodedWhenFfmpegIsInstalled) {
  const char* path = std::getenv("PATH");
  if (!sluice::app::findExecutable("ffmpeg", path ? path : "")) {
    GTEST_SKIP() << "ffmpeg is not installed; the encode path is not tested here";
  }
  TempDir dir("video");
  const auto r = runSluice("run " + kScene + " -o out -q --video --frames 1:2", dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"video.mp4", "video_particles.mp4"}) {
    const fs::path mp4 = dir.path() / "out" / f;
    ASSERT_TRUE(fs::exists(mp4)) << f;
    EXPECT_GT(fs::file_size(mp4), 1000u);
    EXPECT_EQ(cli_test::readFile(mp4).substr(4, 4), "ftyp") << f;  // an MP4 box header
  }
  const auto j = nlohmann::json::parse(cli_test::readFile(dir.path() / "out" / "run.json"));
  EXPECT_EQ(j["video"], nlohmann::json::array({"video.mp4", "video_particles.mp4"}));
}

}  // namespace
