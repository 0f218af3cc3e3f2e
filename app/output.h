#pragma once
/// @file
/// The output folder of a run: refusing to mix into an earlier run, replacing one cleanly on
/// request, and atomic file writes (a file that exists is always complete).

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace sluice::app {

/// Writes `bytes` to a temporary name in the same folder, then renames it into place.
/// Throws InputError naming the path if the folder is not writable.
void writeFileAtomic(const std::filesystem::path& path, std::string_view bytes);

/// The entries of `dir` that show an earlier run (run.json, last_good_state.csv, video.mp4,
/// video_particles.mp4, a frames/, frames_particles/, surface/, cache/ or renders/ folder with
/// files in it), relative to dir. Empty when there is none.
std::vector<std::string> earlierRunFiles(const std::filesystem::path& dir);

/// Makes `dir` ready for a run. An earlier run is refused (InputError mentioning --overwrite)
/// unless `overwrite`, in which case its outputs (and only those) are removed first. Creates
/// dir, dir/frames when `frames` and dir/frames_particles when `particles`; checks that dir is
/// writable. With `resume` the earlier run is kept as it is (sluice run --resume continues it).
/// Throws InputError.
void prepareOutputFolder(const std::filesystem::path& dir, bool overwrite, bool frames,
                         bool particles = false, bool resume = false);

}  // namespace sluice::app
