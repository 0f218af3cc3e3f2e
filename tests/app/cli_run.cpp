// End to end: `sluice run` on the tiny scenes in scenes/test/ writes the frames and a run.json
// whose counts match what is on disk and what `sluice check` printed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "app/scene.h"
#include "app/sha256.h"
#include "cli_util.h"

using namespace cli_test;
using nlohmann::json;

namespace {

/// The number after "<label>: " in check's output, or -1.
long long checkValue(const std::string& text, const std::string& label) {
  std::smatch m;
  if (std::regex_search(text, m, std::regex("(^|\n)" + label + ": ([0-9]+)"))) {
    return std::stoll(m[2]);
  }
  return -1;
}

/// Width and height from a PNG's IHDR chunk; {-1, -1} if it is not a PNG.
std::pair<int, int> pngSize(const fs::path& p) {
  const std::string bytes = readFile(p);
  const std::string signature = "\x89PNG\r\n\x1a\n";
  if (bytes.size() < 24 || bytes.compare(0, 8, signature) != 0 || bytes.compare(12, 4, "IHDR"))
    return {-1, -1};
  auto be32 = [&](std::size_t at) {
    return (static_cast<unsigned char>(bytes[at]) << 24) |
           (static_cast<unsigned char>(bytes[at + 1]) << 16) |
           (static_cast<unsigned char>(bytes[at + 2]) << 8) |
           static_cast<unsigned char>(bytes[at + 3]);
  };
  return {static_cast<int>(be32(16)), static_cast<int>(be32(20))};
}

std::vector<std::string> filesIn(const fs::path& dir) {
  std::vector<std::string> names;
  if (!fs::is_directory(dir)) return names;
  for (const auto& e : fs::directory_iterator(dir))
    names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

/// check, then run, then compare run.json with check and with the files on disk.
void runAndVerify(const std::string& sceneRelative, bool expectSurface) {
  const std::string scenePath = sourcePath(sceneRelative);
  const sluice::app::Scene scene = sluice::app::loadScene(scenePath);
  TempDir dir("run_" + scene.name);
  const fs::path out = dir.path() / "result";

  const Result check = runSluice("check " + quote(scenePath), dir.path());
  ASSERT_EQ(check.code, 0) << check.err;
  const long long fluid = checkValue(check.out, "fluid particles");
  const long long boundary = checkValue(check.out, "boundary particles");
  ASSERT_GT(fluid, 100) << check.out;
  ASSERT_GT(boundary, 0) << check.out;
  EXPECT_LE(fluid, 5000) << "test scenes must stay tiny";
  EXPECT_NE(check.out.find(expectSurface ? "stages: simulate, surface, render, write"
                                         : "stages: simulate, render, write"),
            std::string::npos)
      << check.out;
  EXPECT_FALSE(fs::exists(dir.path() / "out")) << "check must not write anything";

  const auto start = std::chrono::steady_clock::now();
  const Result r = runSluice("run " + quote(scenePath) + " -o " + quote(out.string()), dir.path());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LT(seconds, 10.0) << "tiny scene too slow";

  // Frames: exactly frame_00000.png .. frame_<N-1>.png, real PNGs of the scene's size, and no
  // temporary files left behind.
  const int frames = scene.frameCount();
  std::vector<std::string> expected;
  for (int i = 0; i < frames; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", i);
    expected.push_back(name);
  }
  EXPECT_EQ(filesIn(out / "frames"), expected);
  for (const auto& name : expected) {
    EXPECT_EQ(pngSize(out / "frames" / name), std::make_pair(scene.view.width, scene.view.height))
        << name;
  }
  EXPECT_EQ(filesIn(out), (std::vector<std::string>{"cache", "frames", "run.json"}));
  // The cache: every frame's particles, the scene as it ran, checkpoints every 10 frames (none
  // after the last frame: the run is complete then).
  std::vector<std::string> cached;
  for (int i = 0; i < frames; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "checkpoint_%05d.slc", i);
    if ((i + 1) % scene.output.checkpointEvery == 0 && i + 1 < frames) cached.push_back(name);
    std::snprintf(name, sizeof name, "frame_%05d.slc", i);
    cached.push_back(name);
  }
  cached.push_back("scene.json");
  std::sort(cached.begin(), cached.end());
  EXPECT_EQ(filesIn(out / "cache"), cached);
  EXPECT_EQ(readFile(out / "cache" / "scene.json"), readFile(scenePath));

  const json j = json::parse(readFile(out / "run.json"));
  EXPECT_EQ(j["status"], "ok");
  EXPECT_TRUE(j["error"].is_null());
  EXPECT_EQ(j["frames_written"], frames);
  EXPECT_EQ(j["frames_planned"], frames);
  EXPECT_EQ(j["particles"]["fluid"], fluid);
  EXPECT_EQ(j["particles"]["boundary"], boundary);
  EXPECT_EQ(j["particles"]["removed"], 0);
  EXPECT_EQ(j["scene"]["sha256"], sluice::app::sha256Hex(readFile(scenePath)));
  EXPECT_EQ(j["scene"]["path"], scenePath);
  EXPECT_FALSE(j["sluice_version"].get<std::string>().empty());
  EXPECT_NEAR(j["simulated_time"].get<double>(), scene.endTime(), 1e-9);
  EXPECT_GT(j["steps"].get<long long>(), 10);
  EXPECT_GT(j["time_step"]["min"].get<double>(), 0.0);
  // A tiny dam break at c0 = 10 sqrt(2 g H) stays weakly compressible: about 1 %, well under
  // 10 %.
  EXPECT_GT(j["density_deviation"]["max"].get<double>(), 0.0);
  EXPECT_LT(j["density_deviation"]["max"].get<double>(), 0.1);
  for (const char* stage : {"simulation", "surface", "render", "writing", "total"})
    EXPECT_GE(j["wall_seconds"][stage].get<double>(), 0.0) << stage;
  EXPECT_GT(j["wall_seconds"]["simulation"].get<double>(), 0.0);
  EXPECT_GT(j["wall_seconds"]["render"].get<double>(), 0.0);
  EXPECT_FALSE(j["solver_stage_seconds"].empty());
  EXPECT_NE(j["renderer"].get<std::string>().find("llvmpipe"), std::string::npos);
  std::vector<std::string> stages = {"simulate", "render", "write"};
  if (expectSurface) stages.insert(stages.begin() + 1, "surface");
  EXPECT_EQ(j["stages"].get<std::vector<std::string>>(), stages);
  if (expectSurface) {
    EXPECT_EQ(j["surface"]["frames"], frames);
    EXPECT_GT(j["surface"]["triangles_min"].get<long long>(), 100);
    // Every particle of the last frame is either rasterised or counted as dropped, never lost
    // silently; at this voxel size none should be dropped.
    EXPECT_EQ(j["surface"]["particles_rasterized_last_frame"].get<long long>() +
                  j["surface"]["particles_dropped_last_frame"].get<long long>(),
              fluid);
    EXPECT_EQ(j["surface"]["particles_dropped_total"], 0);
    EXPECT_GT(j["wall_seconds"]["surface"].get<double>(), 0.0);
  } else {
    EXPECT_TRUE(j["surface"].is_null());
  }

  // Not a terminal: plain progress lines, one per frame, no carriage returns.
  EXPECT_EQ(r.err.find('\r'), std::string::npos);
  for (int i = 1; i <= frames; ++i) {
    const std::string line = "frame " + std::to_string(i) + "/" + std::to_string(frames);
    EXPECT_NE(r.err.find(line), std::string::npos) << r.err;
  }
  EXPECT_NE(r.out.find("sluice: done: " + std::to_string(frames) + " frames"), std::string::npos)
      << r.out;
}

}  // namespace

TEST(CliRun, Tiny2dWritesFramesAndMatchingRunJson) {
  runAndVerify("scenes/test/tiny_2d.json", false);
}

TEST(CliRun, Tiny3dWritesFramesAndMatchingRunJson) {
  runAndVerify("scenes/test/tiny_3d.json", true);
}

TEST(CliRun, NoFramesRunsNoSurfaceAndNoRenderer) {
  TempDir dir("noframes");
  const fs::path out = dir.path() / "result";
  const Result r = runSluice("run " + quote(sourcePath("scenes/test/tiny_2d_noframes.json")) +
                                 " -o " + quote(out.string()),
                             dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(fs::exists(out / "frames"));
  const json j = json::parse(readFile(out / "run.json"));
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["stages"], json::array({"simulate"}));
  EXPECT_TRUE(j["renderer"].is_null()) << "a GL context was created for a run without frames";
  EXPECT_EQ(j["frames_written"], 0);
  EXPECT_DOUBLE_EQ(j["wall_seconds"]["render"].get<double>(), 0.0);
  EXPECT_NEAR(j["simulated_time"].get<double>(), 0.05, 1e-9);
}

/// A copy of a test scene with `patch` merged in, written into `dir`.
fs::path patchedScene(const std::string& sceneRelative, const json& patch, const fs::path& dir) {
  json j = json::parse(readFile(sourcePath(sceneRelative)), nullptr, true, /*comments=*/true);
  j.merge_patch(patch);
  const fs::path p = dir / "scene.json";
  std::ofstream(p) << j.dump(2);
  return p;
}

TEST(CliRun, SurfaceExportsWithoutFramesWriteVdbAndPlyPerFrame) {
  TempDir dir("exports");
  const fs::path out = dir.path() / "result";
  const fs::path scene =
      patchedScene("scenes/test/tiny_3d.json", json::parse(R"({"output": {"frames": false},
                      "surface": {"export_vdb": true, "export_ply": true,
                                  "method": "averaged_positions"}})"),
                   dir.path());
  const Result r =
      runSluice("run " + quote(scene.string()) + " -o " + quote(out.string()), dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(readFile(out / "run.json"));
  EXPECT_EQ(j["stages"], json::array({"simulate", "surface"}));
  EXPECT_TRUE(j["renderer"].is_null());
  const int frames = j["frames_planned"].get<int>();
  std::vector<std::string> expected;
  for (int i = 0; i < frames; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "surface_%05d", i);
    expected.push_back(std::string(name) + ".ply");
    expected.push_back(std::string(name) + ".vdb");
  }
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(filesIn(out / "surface"), expected);  // and no .tmp left behind
  const std::string ply = readFile(out / "surface" / "surface_00000.ply");
  EXPECT_EQ(ply.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  const std::string vdb = readFile(out / "surface" / "surface_00000.vdb");
  ASSERT_GE(vdb.size(), 8u);
  EXPECT_EQ(static_cast<unsigned char>(vdb[0]), 0x20);  // OpenVDB magic 0x56444220, little endian
  EXPECT_EQ(vdb.substr(1, 3), "BDV");
  EXPECT_EQ(j["surface"]["frames"], frames);
  EXPECT_EQ(j["surface"]["exports"], json::array({"vdb", "ply"}));
  EXPECT_EQ(j["surface"]["method"], "averaged_positions");
  EXPECT_EQ(j["surface"]["mesher"], "sluice");
  EXPECT_GT(j["surface"]["particles_tagged_last_frame"].get<long long>(), 0);
  EXPECT_LT(j["surface"]["particles_tagged_last_frame"].get<long long>(),
            j["particles"]["fluid"].get<long long>());
  // Spray drops are surface particles alone in the tagging support.
  EXPECT_LE(j["surface"]["particles_isolated_last_frame"].get<long long>(),
            j["surface"]["particles_tagged_last_frame"].get<long long>());
  EXPECT_EQ(j["surface"]["particles_dropped_total"], 0);
}

TEST(CliRun, TwoDimensionalRegionViewRendersTheWaterRegion) {
  TempDir dir("region");
  const fs::path out = dir.path() / "result";
  const fs::path scene = patchedScene(
      "scenes/test/tiny_2d.json", json::parse(R"({"surface": {"view_2d": "region"}})"), dir.path());
  const Result r =
      runSluice("run " + quote(scene.string()) + " -o " + quote(out.string()), dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(readFile(out / "run.json"));
  EXPECT_EQ(j["views"], json::array({"region"}));
  EXPECT_EQ(j["frames_written"], j["frames_planned"]);
  EXPECT_EQ(pngSize(out / "frames" / "frame_00000.png"), std::make_pair(160, 90));
}

TEST(CliRun, DefaultOutputFolderIsOutSceneName) {
  TempDir dir("default_out");
  const Result r = runSluice(
      "run --quiet " + quote(sourcePath("scenes/test/tiny_2d_noframes.json")), dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir.path() / "out" / "tiny_2d_noframes" / "run.json"));
}

TEST(CliRun, QuietPrintsNothing) {
  TempDir dir("quiet");
  const Result r =
      runSluice("run -q " + quote(sourcePath("scenes/test/tiny_2d.json")) + " -o o", dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_TRUE(r.err.empty()) << r.err;
}

TEST(CliRun, OverwriteReplacesTheEarlierRunCleanly) {
  TempDir dir("overwrite");
  const fs::path out = dir.path() / "result";
  const std::string scene = quote(sourcePath("scenes/test/tiny_2d.json"));
  ASSERT_EQ(runSluice("run -q " + scene + " -o " + quote(out.string()), dir.path()).code, 0);
  // A stale frame from a longer earlier run, and a user's file beside the outputs.
  std::ofstream(out / "frames" / "frame_00099.png") << "stale";
  std::ofstream(out / "notes.txt") << "mine";

  EXPECT_EQ(runSluice("run -q " + scene + " -o " + quote(out.string()), dir.path()).code, 2);
  const Result r =
      runSluice("run -q --overwrite " + scene + " -o " + quote(out.string()), dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(fs::exists(out / "frames" / "frame_00099.png")) << "stale frame survived";
  EXPECT_EQ(filesIn(out / "frames").size(), 4u);
  EXPECT_EQ(readFile(out / "notes.txt"), "mine") << "--overwrite removed a file it did not write";
  EXPECT_EQ(json::parse(readFile(out / "run.json"))["frames_written"], 4);
}

TEST(CliRun, ThreadsOptionIsRecorded) {
  TempDir dir("threads");
  const fs::path out = dir.path() / "result";
  const Result r =
      runSluice("run -q --threads 1 " + quote(sourcePath("scenes/test/tiny_2d_noframes.json")) +
                    " -o " + quote(out.string()),
                dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(json::parse(readFile(out / "run.json"))["threads"], 1);
}

// blow_up_2d.json validates (every value is in range) but its speed of sound is 100 times too
// low, so the solver's blow-up check fires within the first frame interval.
TEST(CliRun, BlowUpExits3AndRunJsonSaysSo) {
  TempDir dir("blowup");
  const fs::path out = dir.path() / "result";
  const Result r = runSluice(
      "run " + quote(sourcePath("scenes/test/blow_up_2d.json")) + " -o " + quote(out.string()),
      dir.path());
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("sluice: error: numerical failure: "), std::string::npos) << r.err;

  const json j = json::parse(readFile(out / "run.json"));
  EXPECT_EQ(j["status"], "numerical_failure");
  ASSERT_TRUE(j["error"].is_string());
  EXPECT_NE(r.err.find(j["error"].get<std::string>()), std::string::npos)
      << "run.json and stderr disagree";
  EXPECT_LT(j["frames_written"].get<int>(), j["frames_planned"].get<int>());
  EXPECT_EQ(static_cast<int>(filesIn(out / "frames").size()), j["frames_written"].get<int>());

  // The last good state: one CSV row per fluid particle, all finite.
  ASSERT_TRUE(j.contains("last_good_state"));
  EXPECT_EQ(j["last_good_state"]["file"], "last_good_state.csv");
  std::ifstream csv(out / "last_good_state.csv");
  std::string line;
  ASSERT_TRUE(std::getline(csv, line));
  EXPECT_EQ(line, "x,y,z,vx,vy,vz,rho,p");
  long long rows = 0;
  while (std::getline(csv, line)) {
    ++rows;
    std::stringstream cells(line);
    std::string cell;
    int columns = 0;
    while (std::getline(cells, cell, ',')) {
      ++columns;
      EXPECT_TRUE(std::isfinite(std::stod(cell))) << "row " << rows << ": " << line;
    }
    ASSERT_EQ(columns, 8) << line;
  }
  EXPECT_EQ(rows, j["particles"]["fluid"].get<long long>());
}
