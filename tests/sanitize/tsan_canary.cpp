// A deliberate data race, to show that the tsan tree still sees races in code run by oneTBB
// after the ITT bridge and the suppressions (tests/sanitize/tsan.supp) have silenced oneTBB's
// own false positives. Its CTest passes only if TSan reports the race on `hits`, in this file.
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cstdio>
#include <vector>

int main() {
  std::vector<double> values(200000);
  long hits = 0;  // shared by every thread, unprotected: the race TSan must report
  tbb::task_arena(2).execute([&] {
    for (int rep = 0; rep < 4; ++rep) {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, values.size()), [&](const auto& r) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
          values[i] = 0.5 * static_cast<double>(i);
          if (i % 1000 == 0) ++hits;
        }
      });
    }
  });
  std::printf("hits %ld\n", hits);
  return 0;
}
