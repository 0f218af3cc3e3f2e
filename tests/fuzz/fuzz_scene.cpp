// libFuzzer target: the scene loader (app/scene.h parseScene) on arbitrary text. The contract it
// checks: any input is either a valid scene or refused with sluice::InputError. Any other
// exception, a crash, a sanitizer report (ASan, UBSan, LeakSanitizer), a hang (-timeout) or an
// allocation beyond -rss_limit_mb is a bug. Run by tests/fuzz/CMakeLists.txt (docs/robustness.md).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string_view>

#include "app/scene.h"
#include "common/errors.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const sluice::app::Scene scene = sluice::app::parseScene(text, "fuzz.json", "fuzz.json");
    // A scene that loads must answer the questions a run asks of it first.
    if (scene.frameCount() < 1) {
      std::fprintf(stderr, "fuzz_scene: a loaded scene has %d frames\n", scene.frameCount());
      std::abort();
    }
  } catch (const sluice::InputError&) {
    // Refused with a message: the expected outcome for hostile input.
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_scene: escaped a non-InputError exception: %s\n", e.what());
    std::abort();
  }
  return 0;
}
