// Linked into every test of the tsan tree (tests/sanitize/CMakeLists.txt). Two things TSan needs
// to judge code that runs on oneTBB (docs/robustness.md):
// 1. libtbb must report its task hand-overs: before TBB starts (it starts on first use, after
//    static initialisation), point it at the ITT collector that forwards them to TSan
//    (tsan_itt_bridge.cpp). An environment that already names a collector is left alone.
// 2. TSan's options: the suppressions file (tsan.supp, each entry says why it is a false
//    positive), and every report fails the test (exit code 66).
#include <cstdlib>

namespace {

struct UseTbbCollector {
  UseTbbCollector() {
    setenv("INTEL_LIBITTNOTIFY64", SLUICE_TSAN_ITT_BRIDGE, /*overwrite=*/0);
    // ITT groups libtbb initialises; "sync" holds the task hand-over events.
    setenv("INTEL_ITTNOTIFY_GROUPS", "sync", 0);
  }
};
const UseTbbCollector useTbbCollector;

}  // namespace

extern "C" const char* __tsan_default_options() {
  return "suppressions=" SLUICE_TSAN_SUPPRESSIONS " exitcode=66 second_deadlock_stack=1";
}
