#pragma once
/// @file
/// MP4 encoding of a run's frames with an installed ffmpeg (`sluice run --video`, or the scene's
/// /output/video). ffmpeg is optional: Sluice never links or ships it.

#include <filesystem>
#include <optional>
#include <string>

namespace sluice::app {

/// The first executable file called `name` in the colon-separated `searchPath` (normally
/// $PATH), or nothing.
std::optional<std::filesystem::path> findExecutable(const std::string& name,
                                                    const std::string& searchPath);

/// ffmpeg from $PATH, or InputError saying what to install (checked before a run starts, so a
/// missing ffmpeg costs no simulation).
std::filesystem::path requireFfmpeg();

/// Encodes `framesDir`/frame_%05d.png starting at `firstFrame` at `fps` into `output` (H.264,
/// yuv420p, CRF 18; odd sizes padded to even) through a temporary name renamed into place.
/// Throws Error with ffmpeg's exit status if it fails.
void encodeVideo(const std::filesystem::path& ffmpeg, const std::filesystem::path& framesDir,
                 int firstFrame, double fps, const std::filesystem::path& output);

}  // namespace sluice::app
