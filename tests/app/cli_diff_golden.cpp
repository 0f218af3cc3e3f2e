// Golden frames: the golden scenes (scenes/test/golden_*.json: a 3D dam break with every effect,
// the particle view and a keyframed camera; a 2D dam break with discs and the particle view)
// rendered by the real binary and compared with tests/golden/ through `sluice diff`.
//
// Tolerance: --threshold 8 --max-fraction 0.01, i.e. at most 1 % of the pixels of each frame may
// differ by more than 8 levels in a channel. On the reference build (Debian 12, Mesa 22.3.6
// llvmpipe) the frames are byte-identical, across runs and thread counts; the room is for
// another Mesa or LLVM rasterising triangle edges and rounding shading slightly differently.
// Regenerate the golden frames only with scripts/update-golden (docs/rendering.md). A failing
// comparison leaves heat maps in golden_diff_<scene>_<view>/ in the test's working folder.

#include <gtest/gtest.h>

#include "cli_util.h"

namespace {

using cli_test::runSluice;
using cli_test::sourcePath;
using cli_test::TempDir;
namespace fs = std::filesystem;

void checkGoldenScene(const std::string& name) {
  TempDir dir("golden_" + name);
  const auto run = runSluice(
      "run " + cli_test::quote(sourcePath("scenes/test/" + name + ".json")) + " -o out -q",
      dir.path());
  ASSERT_EQ(run.code, 0) << run.err;
  for (const std::string view : {"frames", "frames_particles"}) {
    SCOPED_TRACE(name + "/" + view);
    const fs::path golden = fs::path(SLUICE_SOURCE_DIR) / "tests" / "golden" / name / view;
    ASSERT_TRUE(fs::is_directory(golden)) << golden << " missing: run scripts/update-golden";
    const fs::path heat = fs::current_path() / ("golden_diff_" + name + "_" + view);
    fs::remove_all(heat);
    const auto diff =
        runSluice("diff " + cli_test::quote(golden.string()) + " out/" + view +
                      " --threshold 8 --max-fraction 0.01 --out " + cli_test::quote(heat.string()),
                  dir.path());
    EXPECT_EQ(diff.code, 0) << diff.out << diff.err;
    EXPECT_NE(diff.out.find("0 out of tolerance, 0 missing"), std::string::npos) << diff.out;
    if (diff.code == 0) fs::remove_all(heat);
  }
}

TEST(GoldenFrames, Scene3dWithEveryEffectAndTheParticleView) {
  checkGoldenScene("golden_3d");
}

TEST(GoldenFrames, Scene2dDiscsAndTheParticleView) {
  checkGoldenScene("golden_2d");
}

}  // namespace
