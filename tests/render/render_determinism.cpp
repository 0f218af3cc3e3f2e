// Byte-identical frames whatever the llvmpipe thread count. LP_NUM_THREADS is read once, when
// Mesa creates its screen, so each thread count needs its own process: this test binary
// re-runs itself with `--render-child DIR` under different LP_NUM_THREADS values and compares
// the PNGs the children write with frames rendered in this process.

#include <gtest/gtest.h>

#include <unistd.h>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include "render/gl/png_io.h"
#include "render/gl/renderer.h"
#include "render_test_util.h"

namespace sluice::render {
namespace {

namespace fs = std::filesystem;

View sceneView() {
  View view;
  view.width = 480;
  view.height = 270;
  view.camera.position = {1.2f, 0.9f, 2.2f};
  view.camera.target = {0.0f, -0.2f, 0.0f};
  view.containerMin = {-0.8f, -1.0f, -0.8f};
  view.containerMax = {0.8f, 0.2f, 0.8f};
  return view;
}

std::vector<Eigen::Vector3f> discCentres() {
  std::vector<Eigen::Vector3f> centres;
  for (int j = 0; j < 60; ++j) {
    for (int i = 0; i < 40; ++i)
      centres.emplace_back(-0.78f + 0.01f * i, -0.98f + 0.01f * j, 0);
  }
  return centres;
}

View discView() {
  View view = sceneView();
  view.camera.position = {0.0f, -0.4f, 2.0f};
  view.camera.target = {0.0f, -0.4f, 0.0f};
  view.containerMax.z() = view.containerMin.z() = 0.0f;
  return view;
}

/// Frames every process renders: a sphere over the floor and a block of discs.
std::pair<Image, Image> renderScenes() {
  Renderer renderer(sceneView().width, sceneView().height);
  return {renderer.renderMesh(test::uvSphere({0.0f, -0.3f, 0.0f}, 0.6f, 64, 32), sceneView()),
          renderer.renderDiscs(discCentres(), 0.007f, discView())};
}

int renderChild(const fs::path& dir) {
  const auto [mesh, discs] = renderScenes();
  writePng(dir / "mesh.png", mesh);
  writePng(dir / "discs.png", discs);
  return 0;
}

TEST(RenderDeterminism, SameBytesForEveryLlvmpipeThreadCount) {
  const auto [mesh, discs] = renderScenes();
  const fs::path self = fs::read_symlink("/proc/self/exe");
  const fs::path root =
      fs::temp_directory_path() / ("sluice_render_threads_" + std::to_string(::getpid()));
  for (const char* threads : {"0", "1", "3"}) {
    const fs::path dir = root / threads;
    fs::create_directories(dir);
    const std::string command = std::string("LP_NUM_THREADS=") + threads + " '" + self.string() +
                                "' --render-child '" + dir.string() + "'";
    ASSERT_EQ(std::system(command.c_str()), 0) << command;
    EXPECT_TRUE(readPng(dir / "mesh.png").rgb == mesh.rgb) << "mesh, LP_NUM_THREADS=" << threads;
    EXPECT_TRUE(readPng(dir / "discs.png").rgb == discs.rgb) << "discs, LP_NUM_THREADS=" << threads;
  }
  fs::remove_all(root);
}

}  // namespace
}  // namespace sluice::render

int main(int argc, char** argv) {
  if (argc == 3 && std::strcmp(argv[1], "--render-child") == 0) {
    return sluice::render::renderChild(argv[2]);
  }
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
