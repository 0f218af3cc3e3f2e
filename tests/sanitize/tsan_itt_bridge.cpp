// Tells ThreadSanitizer about oneTBB's synchronisation. Debian's libtbb is not built with TSan,
// so the hand-over of a task from the thread that spawns it to the thread that steals and runs
// it (lock-free atomics inside libtbb.so) is invisible to TSan, and every parallel_for body
// would be reported as racing with the code around the loop (hundreds of false reports, most of
// them inside TBB's own blocked_range and partitioner). oneTBB marks exactly these hand-overs
// for Intel Inspector, another happens-before race detector, through the ITT notification API:
// "releasing" an address before publishing work, "acquired" after taking it. libtbb loads the
// ITT collector named by INTEL_LIBITTNOTIFY64; this library is one, and forwards the two events
// to TSan's own annotations, which create the same happens-before edges. Real races in Sluice's
// code (two threads touching one value with no TBB hand-over between them) stay visible.
// Loaded by the tsan tree's tests (tests/sanitize/CMakeLists.txt, docs/robustness.md).

extern "C" {
// TSan runtime (compiler-rt tsan_interface.h), resolved from the instrumented executable.
void __tsan_acquire(void* addr);
void __tsan_release(void* addr);

// ITT collector entry points, found by name with dlsym (ittnotify_static.c: a library that
// exports __itt_api_version is read as an API version 1 collector, every pointer by name).
__attribute__((visibility("default"))) int __itt_api_version() {
  return 1;
}
__attribute__((visibility("default"))) void __itt_sync_releasing(void* addr) {
  __tsan_release(addr);
}
__attribute__((visibility("default"))) void __itt_sync_acquired(void* addr) {
  __tsan_acquire(addr);
}
}
