#include "app/output.h"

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
constexpr const char* kOutputFolders[] = {"frames", "frames_particles", "surface", "probes",
                                          "particles"};

std::string quoted(const fs::path& p) {
  return "'" + p.string() + "'";
}

}  // namespace

void writeFileAtomic(const fs::path& path, std::string_view bytes) {
  const fs::path temp =
      path.parent_path() / ("." + path.filename().string() + ".tmp" + std::to_string(::getpid()));
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) {
      throw InputError("cannot write " + quoted(path) + ": " + std::strerror(errno));
    }
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      const std::string reason = std::strerror(errno);
      out.close();
      std::error_code ignored;
      fs::remove(temp, ignored);
      throw InputError("cannot write " + quoted(path) + ": " + reason);
    }
  }
  std::error_code ec;
  fs::rename(temp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    throw InputError("cannot write " + quoted(path) + ": " + ec.message());
  }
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

void prepareOutputFolder(const fs::path& dir, bool overwrite, bool frames, bool particles) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError("output folder " + quoted(dir) + " exists and is not a folder");

  const auto earlier = earlierRunFiles(dir);
  if (!earlier.empty() && !overwrite) {
    std::string list;
    for (const auto& f : earlier)
      list += (list.empty() ? "" : ", ") + f;
    throw InputError("output folder " + quoted(dir) + " holds an earlier run (" + list +
                     "); use --overwrite to replace it, or -o to choose another folder");
  }
  if (overwrite) {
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
