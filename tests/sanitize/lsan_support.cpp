// LeakSanitizer's built-in suppressions for the executables of the ASan + UBSan tree
// (docs/robustness.md, "LeakSanitizer and OSMesa"). Debian's OSMesa (not instrumented) keeps
// a few hundred bytes of global state from the first OSMesaMakeCurrent until exit, whether or
// not its context is destroyed: a program that only creates, makes current and destroys one
// context leaks the same 16-byte block and its children. The entry matches only allocations
// whose stack has a frame in libOSMesa; a leak of ours has none (ubsan_scope's "leak" mode
// checks that it is still reported).
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libOSMesa.so\n";
}
