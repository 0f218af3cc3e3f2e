// PNG writing and reading: exact round trip, atomic writes, errors that name the path.

#include <gtest/gtest.h>
#include <png.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "common/errors.h"
#include "render/gl/png_io.h"

namespace sluice::render {
namespace {

namespace fs = std::filesystem;

/// A fresh folder per test under the system temp folder, removed afterwards.
class PngTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    mDir = fs::temp_directory_path() /
           ("sluice_render_png_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(mDir);
    fs::create_directories(mDir);
  }
  void TearDown() override { fs::remove_all(mDir); }

  /// Every entry of the folder, to prove no temporary file was left behind.
  std::vector<std::string> entries() const {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(mDir))
      out.push_back(e.path().filename());
    return out;
  }

  fs::path mDir;
};

Image noise(int w, int h, unsigned seed) {
  Image image(w, h);
  std::mt19937 rng(seed);
  for (auto& b : image.rgb)
    b = static_cast<std::uint8_t>(rng() & 0xff);
  return image;
}

template <typename F>
std::string thrownInputError(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("wrong exception type: ") + e.what();
  }
  return "nothing thrown";
}

TEST_F(PngTest, RoundTripIsExact) {
  // Odd width so rows are not 4-byte aligned.
  const Image image = noise(37, 23, 7);
  const fs::path path = mDir / "noise.png";
  writePng(path, image);
  const Image back = readPng(path);
  EXPECT_EQ(back.width, 37);
  EXPECT_EQ(back.height, 23);
  EXPECT_TRUE(back.rgb == image.rgb);
  EXPECT_EQ(entries(), std::vector<std::string>{"noise.png"});
}

TEST_F(PngTest, OverwriteReplacesTheWholeFile) {
  const fs::path path = mDir / "frame.png";
  writePng(path, noise(64, 64, 1));
  const Image small = noise(3, 2, 2);
  writePng(path, small);
  EXPECT_TRUE(readPng(path).rgb == small.rgb);
  EXPECT_EQ(entries(), std::vector<std::string>{"frame.png"});
}

TEST_F(PngTest, MissingFolderThrowsInputErrorNamingIt) {
  const fs::path path = mDir / "no" / "such" / "folder" / "frame.png";
  const std::string message = thrownInputError([&] { writePng(path, noise(4, 4, 3)); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_TRUE(entries().empty());
}

TEST_F(PngTest, FolderThatIsAFileThrowsInputError) {
  // Tests run as root here, so permission bits cannot make a folder unwritable; a "folder"
  // that is a regular file can never be written into, for any user.
  const fs::path notAFolder = mDir / "plain_file";
  std::ofstream(notAFolder) << "x";
  const fs::path path = notAFolder / "frame.png";
  const std::string message = thrownInputError([&] { writePng(path, noise(4, 4, 3)); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_EQ(entries(), std::vector<std::string>{"plain_file"});
}

TEST_F(PngTest, ReadOnlyFolderThrowsInputError) {
  if (::geteuid() == 0) GTEST_SKIP() << "root ignores permission bits; see FolderThatIsAFile";
  const fs::path folder = mDir / "read_only";
  fs::create_directories(folder);
  fs::permissions(folder, fs::perms::owner_read | fs::perms::owner_exec);
  const fs::path path = folder / "frame.png";
  const std::string message = thrownInputError([&] { writePng(path, noise(4, 4, 3)); });
  fs::permissions(folder, fs::perms::owner_all);
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_TRUE(fs::is_empty(folder));
}

TEST_F(PngTest, FailedRenameLeavesNoTemporaryFile) {
  // The temporary is written completely, then renaming it onto a non-empty folder fails: the
  // error names the target and the temporary is removed.
  const fs::path path = mDir / "frame.png";
  fs::create_directories(path / "occupied");
  const std::string message = thrownInputError([&] { writePng(path, noise(8, 8, 4)); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_EQ(entries(), std::vector<std::string>{"frame.png"});
  EXPECT_TRUE(fs::is_directory(path / "occupied"));
}

TEST_F(PngTest, ReadingMissingFileThrowsInputErrorNamingIt) {
  const fs::path path = mDir / "missing.png";
  const std::string message = thrownInputError([&] { readPng(path); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
}

TEST_F(PngTest, ReadingTruncatedOrGarbageFileThrowsInputError) {
  const fs::path path = mDir / "cut.png";
  writePng(path, noise(200, 100, 5));  // noise does not compress: the file is ~60 kB
  const auto size = fs::file_size(path);
  for (std::uintmax_t keep : {size / 2, std::uintmax_t{40}, std::uintmax_t{4}, std::uintmax_t{0}}) {
    fs::resize_file(path, keep);
    const std::string message = thrownInputError([&] { readPng(path); });
    EXPECT_NE(message.find(path.string()), std::string::npos) << "kept " << keep << ": " << message;
  }
  std::ofstream(path, std::ios::trunc) << "this is not a PNG file at all, just some text";
  const std::string message = thrownInputError([&] { readPng(path); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
}

TEST_F(PngTest, ReadsOtherFormatsAsRgb8) {
  // An 8-bit greyscale PNG written with libpng directly: each grey value g must come back as
  // r = g = b = g exactly (no gamma change: both sides are sRGB).
  const fs::path path = mDir / "grey.png";
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  png.width = 4;
  png.height = 1;
  png.format = PNG_FORMAT_GRAY;  // 8-bit grey
  const std::uint8_t grey[4] = {0, 64, 200, 255};
  ASSERT_NE(png_image_write_to_file(&png, path.c_str(), 0, grey, 4, nullptr), 0) << png.message;
  const Image image = readPng(path);
  ASSERT_EQ(image.width, 4);
  ASSERT_EQ(image.height, 1);
  for (int x = 0; x < 4; ++x) {
    for (int c = 0; c < 3; ++c)
      EXPECT_EQ(image.pixel(x, 0)[c], grey[x]) << x << "," << c;
  }
}

TEST_F(PngTest, EmptyImageIsRejected) {
  EXPECT_THROW(writePng(mDir / "empty.png", Image{}), Error);
  EXPECT_TRUE(entries().empty());
}

}  // namespace
}  // namespace sluice::render
