// libFuzzer target: the cache reader (app/cache.h) on arbitrary bytes, as frame file and as
// checkpoint. The CRC-32 is not compared (decodeCacheFile's verifyChecksum = false), or the
// fuzzer would never get past it; the checksummed path is the same code plus one comparison.
// Contract: any input is read or refused with sluice::InputError; anything else (another
// exception, a crash, a sanitizer report, a hang, an allocation beyond -rss_limit_mb) is a bug.
// Run by tests/fuzz/CMakeLists.txt (docs/robustness.md); crashes found are kept in
// tests/fuzz/cache_regressions/ and replayed by unit_cache.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string_view>

#include "app/cache.h"
#include "common/errors.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    const sluice::app::CacheFile file = sluice::app::decodeCacheFile(bytes, "fuzz.slc", false);
    // Both interpretations, whatever the kind says: each must check what it reads.
    try {
      sluice::app::frameFromArrays(file.arrays, "fuzz.slc");
    } catch (const sluice::InputError&) {
    }
    sluice::sim::SolverState state, probes;
    sluice::app::checkpointFromArrays(file.arrays, "fuzz.slc", &state, &probes);
  } catch (const sluice::InputError&) {
    // Refused with a message: the expected outcome for hostile input.
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_cache: escaped a non-InputError exception: %s\n", e.what());
    std::abort();
  }
  return 0;
}
