#pragma once
/// @file
/// DIR/cache/: the binary files that keep what a run computed (docs/cache-format.md).
///
/// One container format for two kinds of file: a frame file per output frame (the fluid
/// particles of a ParticleFrame, enough to re-render) and a checkpoint (the solver's whole
/// SolverState plus the run's bookkeeping, enough to continue bit for bit). Both are a list of
/// named, typed arrays behind a magic number and a format version, closed by a CRC-32 of every
/// byte before it. The reader trusts nothing: every length is checked against the bytes that
/// are there before anything is allocated (it is a fuzz target).

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sim/frame.h"
#include "sim/state.h"

namespace sluice::app {

/// The format version this build writes and reads.
inline constexpr std::uint32_t kCacheFormatVersion = 1;

/// What a cache file holds (the numbers are the file's kind codes).
enum class CacheKind : std::uint32_t { Frame = 1, Checkpoint = 2 };

/// A decoded cache file: its kind and its arrays, in file order.
struct CacheFile {
  CacheKind kind = CacheKind::Frame;
  sim::SolverState arrays;
};

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320; the one zlib and Python's
/// zlib.crc32 compute) of `bytes`, continuing from `crc` (0 to start).
std::uint32_t crc32(std::string_view bytes, std::uint32_t crc = 0);

/// The file's bytes. Throws InputError for a name longer than 63 bytes or an unknown type.
std::string encodeCacheFile(CacheKind kind, const sim::SolverState& arrays);

/// Parses and checks a whole file (magic, version, CRC-32, every header and length). Throws
/// InputError "<displayName>: <what is wrong>". With `verifyChecksum` false the CRC is not
/// compared (for the fuzz target, which would otherwise never get past it).
CacheFile decodeCacheFile(std::string_view bytes, const std::string& displayName,
                          bool verifyChecksum = true);

/// Reads and decodes `path`. Throws InputError.
CacheFile readCacheFile(const std::filesystem::path& path);

/// The arrays of a frame file for output frame `index`.
sim::SolverState frameArrays(const sim::ParticleFrame& frame, int index);

/// The frame a frame file holds, checked for consistent counts and dimension. Throws InputError
/// "<displayName>: ...". `index` receives the frame number stored in the file.
sim::ParticleFrame frameFromArrays(const sim::SolverState& arrays, const std::string& displayName,
                                   int* index = nullptr);

/// "frame_00042.slc" and "checkpoint_00042.slc": the cache files of output frame i.
std::string cacheFrameName(int i);
std::string checkpointName(int i);

/// The run's side of a checkpoint: what the state belongs to.
struct CheckpointInfo {
  int frame = -1;          ///< the last output frame done when it was taken
  int firstFrame = 0;      ///< the run's frame range (--frames)
  int lastFrame = -1;      ///<
  std::string simSha256;   ///< Scene::simSha256 of the scene that ran
  std::string lookSha256;  ///< Scene::lookSha256
};

/// A checkpoint file's arrays: the info under "run/", the solver state under "solver/", the
/// probe recorder's under "probes/" (empty without probes).
sim::SolverState checkpointArrays(const CheckpointInfo& info, const sim::SolverState& state,
                                  const sim::SolverState& probes = {});

/// Splits a checkpoint's arrays back. Throws InputError "<displayName>: ...".
CheckpointInfo checkpointFromArrays(const sim::SolverState& arrays, const std::string& displayName,
                                    sim::SolverState* state, sim::SolverState* probes = nullptr);

/// Checkpoint files in `cacheDir` by frame number, newest first.
std::vector<std::pair<int, std::filesystem::path>> listCheckpoints(
    const std::filesystem::path& cacheDir);

}  // namespace sluice::app
