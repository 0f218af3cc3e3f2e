// `sluice diff` through the real binary: each metric on images with known answers, the exit
// codes (0 within tolerance, 1 not, 2 bad input), heat maps, and folder comparison with missing
// frames.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "cli_util.h"
#include "render/gl/png_io.h"

namespace {

using cli_test::runSluice;
using cli_test::TempDir;
using sluice::render::Image;
namespace fs = std::filesystem;

Image gradient(int w, int h) {
  Image im(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = im.pixel(x, y);
      p[0] = static_cast<std::uint8_t>(40 + (x * 150) / w);
      p[1] = static_cast<std::uint8_t>(40 + (y * 150) / h);
      p[2] = 100;
    }
  return im;
}

Image offset(Image im, int k) {
  for (auto& v : im.rgb)
    v = static_cast<std::uint8_t>(v + k);
  return im;
}

TEST(CliDiff, IdenticalFilesMatch) {
  TempDir dir("diff_same");
  sluice::render::writePng(dir.path() / "a.png", gradient(64, 32));
  sluice::render::writePng(dir.path() / "b.png", gradient(64, 32));
  const auto r = runSluice("diff a.png b.png", dir.path());
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("max 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("PSNR inf dB"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("SSIM 1.000000"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("within tolerance"), std::string::npos) << r.out;
}

TEST(CliDiff, UniformOffsetHasItsPsnrAndObeysTheTolerances) {
  // Every channel +5: max 5, every pixel over a threshold below 5, PSNR = 20 log10(255 / 5).
  TempDir dir("diff_offset");
  sluice::render::writePng(dir.path() / "a.png", gradient(64, 32));
  sluice::render::writePng(dir.path() / "b.png", offset(gradient(64, 32), 5));
  auto r = runSluice("diff a.png b.png", dir.path());
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  char psnr[32];
  std::snprintf(psnr, sizeof psnr, "PSNR %.2f dB", 20.0 * std::log10(255.0 / 5.0));
  EXPECT_NE(r.out.find(psnr), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("max 5, over 0: 2048 px (100.0000 %)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("DIFFERENT"), std::string::npos);
  r = runSluice("diff a.png b.png --threshold 5", dir.path());
  EXPECT_EQ(r.code, 0) << r.out;
  r = runSluice("diff a.png b.png --threshold 4 --max-fraction 1", dir.path());
  EXPECT_EQ(r.code, 0) << r.out;
  r = runSluice("diff a.png b.png --threshold 4 --max-fraction 0.5", dir.path());
  EXPECT_EQ(r.code, 1) << r.out;
}

TEST(CliDiff, HeatMapIsWritten) {
  TempDir dir("diff_heat");
  Image b = gradient(40, 20);
  b.pixel(10, 5)[0] = 255;
  sluice::render::writePng(dir.path() / "a.png", gradient(40, 20));
  sluice::render::writePng(dir.path() / "b.png", b);
  const auto r = runSluice("diff a.png b.png --threshold 2 --out heat.png", dir.path());
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  const Image heat = sluice::render::readPng(dir.path() / "heat.png");
  ASSERT_EQ(heat.width, 40);
  ASSERT_EQ(heat.height, 20);
  EXPECT_GT(heat.pixel(10, 5)[0], 150);
  EXPECT_EQ(heat.pixel(0, 0)[0], heat.pixel(0, 0)[2]);  // grey context elsewhere
  EXPECT_NE(r.out.find("over 2: 1 px"), std::string::npos) << r.out;
}

TEST(CliDiff, SizeMismatchIsADifferenceNotAnError) {
  TempDir dir("diff_size");
  sluice::render::writePng(dir.path() / "a.png", gradient(40, 20));
  sluice::render::writePng(dir.path() / "b.png", gradient(40, 21));
  const auto r = runSluice("diff a.png b.png", dir.path());
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("DIFFERENT size 40x20 vs 40x21"), std::string::npos) << r.out;
}

TEST(CliDiff, BadInputExitsTwo) {
  TempDir dir("diff_bad");
  sluice::render::writePng(dir.path() / "a.png", gradient(8, 8));
  fs::create_directories(dir.path() / "folder");
  {
    std::FILE* f = std::fopen((dir.path() / "junk.png").c_str(), "wb");
    std::fputs("not a png", f);
    std::fclose(f);
  }
  for (const char* args :
       {"diff a.png missing.png", "diff a.png folder", "diff a.png junk.png",
        "diff a.png a.png --threshold 300", "diff a.png", "diff folder folder"}) {
    const auto r = runSluice(args, dir.path());
    EXPECT_EQ(r.code, 2) << args << "\n" << r.out << r.err;
    EXPECT_NE(r.err.find("sluice: error:"), std::string::npos) << args << r.err;
  }
}

TEST(CliDiff, FoldersMatchByNameAndCountMissingFrames) {
  TempDir dir("diff_folders");
  fs::create_directories(dir.path() / "a");
  fs::create_directories(dir.path() / "b");
  for (int i = 0; i < 3; ++i) {
    const std::string name = "frame_0000" + std::to_string(i) + ".png";
    sluice::render::writePng(dir.path() / "a" / name, gradient(30, 20));
    sluice::render::writePng(dir.path() / "b" / name,
                             i == 1 ? offset(gradient(30, 20), 9) : gradient(30, 20));
  }
  auto r = runSluice("diff a b --threshold 10", dir.path());
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("compared 3 frames: 3 within tolerance, 0 out of tolerance, 0 missing"),
            std::string::npos)
      << r.out;
  r = runSluice("diff a b --out heat", dir.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("2 within tolerance, 1 out of tolerance"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(dir.path() / "heat" / "frame_00001.png"));
  EXPECT_FALSE(fs::exists(dir.path() / "heat" / "frame_00000.png"));
  fs::remove(dir.path() / "b" / "frame_00002.png");
  r = runSluice("diff a b --threshold 10", dir.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("frame_00002.png: MISSING from b"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1 missing"), std::string::npos) << r.out;
}

}  // namespace
