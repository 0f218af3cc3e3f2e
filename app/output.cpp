#include "app/output.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include "common/errors.h"

namespace sluice::app {
namespace fs = std::filesystem;

namespace {

// What a run writes into its folder. --overwrite removes exactly these, never anything else a
// user may keep beside them.
constexpr const char* kOutputFiles[] = {"run.json", "last_good_state.csv", "video.mp4",
                                        "video_particles.mp4"};
constexpr const char* kOutputFolders[] = {
    "frames", "frames_particles", "surface", "probes", "particles", "cache", "renders"};

std::string quoted(const fs::path& p) {
  return "'" + p.string() + "'";
}

}  // namespace

void writeFileAtomic(const fs::path& path, std::string_view bytes) {
  const fs::path temp =
      path.parent_path() / ("." + path.filename().string() + ".tmp" + std::to_string(::getpid()));
  auto fail = [&](const std::string& reason) -> InputError {
    std::error_code ignored;
    fs::remove(temp, ignored);
    return InputError("cannot write " + quoted(path) + ": " + reason);
  };
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) throw InputError("cannot write " + quoted(path) + ": " + std::strerror(errno));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      // A full disk (ENOSPC) or a file size limit (EFBIG) lands here, not in a half file.
      const std::string reason = std::strerror(n < 0 ? errno : ENOSPC);
      ::close(fd);
      throw fail(reason);
    }
    done += static_cast<std::size_t>(n);
  }
  // On disk before the rename makes it visible: after a power cut the name holds either the old
  // file or the whole new one.
  if (::fsync(fd) != 0) {
    const std::string reason = std::strerror(errno);
    ::close(fd);
    throw fail(reason);
  }
  if (::close(fd) != 0) throw fail(std::strerror(errno));
  std::error_code ec;
  fs::rename(temp, path, ec);
  if (ec) throw fail(ec.message());
}

std::vector<std::string> earlierRunFiles(const fs::path& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  for (const char* name : kOutputFiles) {
    if (fs::exists(dir / name, ec)) found.push_back(name);
  }
  for (const char* name : kOutputFolders) {
    const fs::path sub = dir / name;
    if (fs::is_directory(sub, ec) && !fs::is_empty(sub, ec))
      found.push_back(std::string(name) + "/");
  }
  return found;
}

void prepareOutputFolder(const fs::path& dir, bool overwrite, bool frames, bool particles,
                         bool resume) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError("output folder " + quoted(dir) + " exists and is not a folder");

  const auto earlier = resume ? std::vector<std::string>() : earlierRunFiles(dir);
  if (!earlier.empty() && !overwrite) {
    std::string list;
    for (const auto& f : earlier)
      list += (list.empty() ? "" : ", ") + f;
    throw InputError("output folder " + quoted(dir) + " holds an earlier run (" + list +
                     "); use --overwrite to replace it, or -o to choose another folder");
  }
  if (overwrite && !resume) {
    // Old frames go first so a shorter new run cannot leave stale frames behind.
    for (const char* name : kOutputFolders) {
      fs::remove_all(dir / name, ec);
      if (ec) throw InputError("cannot remove " + quoted(dir / name) + ": " + ec.message());
    }
    for (const char* name : kOutputFiles) {
      fs::remove(dir / name, ec);
      if (ec) throw InputError("cannot remove " + quoted(dir / name) + ": " + ec.message());
    }
  }

  fs::create_directories(dir, ec);
  if (ec) throw InputError("cannot create output folder " + quoted(dir) + ": " + ec.message());
  for (const auto& [wanted, name] :
       {std::pair{frames, "frames"}, {particles, "frames_particles"}}) {
    if (!wanted) continue;
    fs::create_directories(dir / name, ec);
    if (ec)
      throw InputError("cannot create output folder " + quoted(dir / name) + ": " + ec.message());
  }
  // Find out now, not after an hour of simulation, that nothing can be written.
  // (A real write, not access(): root passes access() on read-only mounts.)
  const fs::path probe = dir / (".sluice-write-test" + std::to_string(::getpid()));
  {
    std::ofstream out(probe, std::ios::binary | std::ios::trunc);
    if (!out)
      throw InputError("output folder " + quoted(dir) +
                       " is not writable: " + std::strerror(errno));
  }
  fs::remove(probe, ec);
}

}  // namespace sluice::app
