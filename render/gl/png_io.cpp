#include "render/gl/png_io.h"

#include <png.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <system_error>
#include <vector>

#include "common/errors.h"

namespace sluice::render {

namespace {

std::string quoted(const std::filesystem::path& path) {
  return "'" + path.string() + "'";
}

/// Removes a temporary file unless released; keeps the error paths free of leftovers.
class TempFileGuard {
 public:
  explicit TempFileGuard(std::string path) : mPath(std::move(path)) {}
  ~TempFileGuard() {
    if (!mPath.empty()) ::unlink(mPath.c_str());
  }
  TempFileGuard(const TempFileGuard&) = delete;
  TempFileGuard& operator=(const TempFileGuard&) = delete;
  void release() { mPath.clear(); }

 private:
  std::string mPath;
};

}  // namespace

void writePng(const std::filesystem::path& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3) {
    throw Error("writePng " + quoted(path) +
                ": image is empty or its pixel buffer has the wrong "
                "size (" +
                std::to_string(image.width) + "x" + std::to_string(image.height) + ")");
  }
  if (path.filename().empty())
    throw InputError("cannot write PNG " + quoted(path) + ": no file name");
  const std::filesystem::path folder =
      path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();

  // Same folder as the target so the rename cannot cross file systems; mkstemp makes the name
  // unique, so two writers never share a temporary.
  std::string tempLeaf = ".";
  tempLeaf += path.filename().string();
  tempLeaf += ".tmp-XXXXXX";
  std::string tempName = (folder / tempLeaf).string();
  const int fd = ::mkstemp(tempName.data());
  if (fd < 0) {
    throw InputError("cannot write PNG " + quoted(path) + ": cannot create a file in folder " +
                     quoted(folder) + ": " + std::strerror(errno));
  }
  TempFileGuard guard(tempName);
  // mkstemp creates 0600; frames are meant to be shared like any other output file.
  ::fchmod(fd, 0644);
  FILE* file = ::fdopen(fd, "wb");
  if (file == nullptr) {
    const int err = errno;
    ::close(fd);
    throw InputError("cannot write PNG " + quoted(path) + ": " + std::strerror(err));
  }

  png_image png;
  std::memset(&png, 0, sizeof(png));
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.width);
  png.height = static_cast<png_uint_32>(image.height);
  png.format = PNG_FORMAT_RGB;
  const int written = png_image_write_to_stdio(&png, file, 0, image.rgb.data(),
                                               static_cast<png_int_32>(image.width * 3), nullptr);
  const std::string pngMessage = png.message;
  png_image_free(&png);
  bool ok = written != 0;
  int err = 0;
  if (ok && std::fflush(file) != 0) ok = false, err = errno;
  // Data on disk before the name points at it: a crash leaves the old file or the new one.
  if (ok && ::fsync(::fileno(file)) != 0) ok = false, err = errno;
  if (std::fclose(file) != 0 && ok) ok = false, err = errno;
  if (!ok) {
    throw InputError("cannot write PNG " + quoted(path) + ": " +
                     (err != 0 ? std::string(std::strerror(err)) : pngMessage));
  }
  std::error_code ec;
  std::filesystem::rename(tempName, path, ec);
  if (ec) throw InputError("cannot write PNG " + quoted(path) + ": " + ec.message());
  guard.release();
}

Image readPng(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError("cannot read PNG " + quoted(path) + ": " +
                     (std::filesystem::exists(path, ec) ? "not a regular file" : "no such file"));
  }
  png_image png;
  std::memset(&png, 0, sizeof(png));
  png.version = PNG_IMAGE_VERSION;
  if (png_image_begin_read_from_file(&png, path.c_str()) == 0) {
    const std::string message = png.message;
    png_image_free(&png);
    throw InputError("cannot read PNG " + quoted(path) + ": " + message);
  }
  // The simplified API converts any bit depth, palette, grey or alpha to 8-bit RGB (alpha is
  // composited over black, gamma converted to sRGB).
  png.format = PNG_FORMAT_RGB;
  Image image(static_cast<int>(png.width), static_cast<int>(png.height));
  if (png_image_finish_read(&png, nullptr, image.rgb.data(), static_cast<png_int_32>(png.width * 3),
                            nullptr) == 0) {
    const std::string message = png.message;
    png_image_free(&png);
    throw InputError("cannot read PNG " + quoted(path) + ": " + message);
  }
  png_image_free(&png);
  return image;
}

}  // namespace sluice::render
