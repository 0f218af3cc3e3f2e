#pragma once
/// @file
/// The sluice command line. The only place that catches Sluice's exceptions and turns them into
/// exit codes: 0 success, 1 other failure, 2 bad input, 3 numerical failure.

#include <ostream>

namespace sluice::app {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitNumerical = 3;

/// Parses the arguments, runs the subcommand and returns the exit code. Normal output goes to
/// `out`, progress and errors (one `sluice: error: ...` line each) to `err`.
int runCli(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace sluice::app
