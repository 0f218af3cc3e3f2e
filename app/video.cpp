#include "app/video.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <vector>

#include "common/errors.h"

extern char** environ;

namespace sluice::app {
namespace fs = std::filesystem;

std::optional<fs::path> findExecutable(const std::string& name, const std::string& searchPath) {
  std::stringstream dirs(searchPath);
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (dir.empty()) continue;  // an empty entry would mean the working folder: not trusted
    const fs::path candidate = fs::path(dir) / name;
    std::error_code ec;
    if (fs::is_regular_file(candidate, ec) && ::access(candidate.c_str(), X_OK) == 0)
      return candidate;
  }
  return std::nullopt;
}

fs::path requireFfmpeg() {
  const char* path = std::getenv("PATH");
  if (auto found = findExecutable("ffmpeg", path ? path : "")) return *found;
  throw InputError(
      "--video (or /output/video) needs ffmpeg, which is not installed (not found on PATH); "
      "install it (Debian: apt-get install ffmpeg) or run without video");
}

void encodeVideo(const fs::path& ffmpeg, const fs::path& framesDir, int firstFrame, double fps,
                 const fs::path& output) {
  const fs::path tmp = output.parent_path() / ("." + output.filename().string() + ".tmp.mp4");
  char rate[32];
  std::snprintf(rate, sizeof rate, "%.9g", fps);
  std::vector<std::string> args{ffmpeg.string(),
                                "-nostdin",
                                "-y",
                                "-loglevel",
                                "error",
                                "-framerate",
                                rate,
                                "-start_number",
                                std::to_string(firstFrame),
                                "-i",
                                (framesDir / "frame_%05d.png").string(),
                                "-vf",
                                "pad=ceil(iw/2)*2:ceil(ih/2)*2",
                                "-c:v",
                                "libx264",
                                "-pix_fmt",
                                "yuv420p",
                                "-crf",
                                "18",
                                tmp.string()};
  std::vector<char*> argv;
  for (auto& a : args)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, ffmpeg.c_str(), nullptr, nullptr, argv.data(), environ);
  if (spawned != 0)
    throw Error("video: cannot start " + ffmpeg.string() + ": " + std::strerror(spawned));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw Error(std::string("video: waitpid: ") + std::strerror(errno));
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw Error("video: ffmpeg failed (" +
                (WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                   : std::string("killed by a signal")) +
                ") encoding " + framesDir.string());
  }
  std::error_code ec;
  fs::rename(tmp, output, ec);
  if (ec) throw InputError("video: cannot rename into '" + output.string() + "': " + ec.message());
}

}  // namespace sluice::app
