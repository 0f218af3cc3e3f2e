#pragma once
/// @file
/// `sluice diff A B`: compares two PNG images or two folders of PNG frames with the metrics of
/// render/common/image_diff.h, prints them, writes heat maps on request and decides.

#include <filesystem>
#include <optional>
#include <ostream>

namespace sluice::app {

struct DiffOptions {
  std::filesystem::path a;  ///< a PNG file or a folder of PNG files
  std::filesystem::path b;  ///< same kind as `a`
  /// A pixel is "over" when one of its channels differs by more than this many 8-bit levels.
  int threshold = 0;
  /// An image is within tolerance when at most this fraction of its pixels is over.
  double maxFraction = 0.0;
  /// Heat map: a PNG path when comparing files; a folder (created) when comparing folders, into
  /// which the heat map of every pair out of tolerance is written under the frame's name.
  std::optional<std::filesystem::path> out;
  bool quiet = false;  ///< only the summary line
};

/// Exit code of a diff: 0 every pair within tolerance, 1 some pair out of tolerance, of a
/// different size, or missing from one folder.
int runDiff(const DiffOptions& options, std::ostream& out);

/// Throws InputError (exit 2) for a path that does not exist, a file and a folder compared, an
/// unreadable or non-PNG file, folders without PNG files, or an unwritable --out; these are
/// raised by runDiff before any verdict.

}  // namespace sluice::app
