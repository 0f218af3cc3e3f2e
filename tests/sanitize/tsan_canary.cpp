// A deliberate data race, to show that the tsan tree still sees races in code run by oneTBB
// after the ITT bridge and the suppressions (tests/sanitize/tsan.supp) have silenced oneTBB's
// own false positives. Its CTest passes only if TSan reports the race on `hits`, in this file.
//
// The race must not depend on timing: in a loop body that only sometimes overlaps another
// thread's (an increment every 1000 iterations of a parallel_for), TSan saw it on most runs but
// not on all (once in CI, session 9: the lost increments showed the overlap, TSan reported
// nothing). Here the two tasks of a two-iteration loop first wait for each other through relaxed
// atomics (which give TSan no happens-before edge), then both write `hits` many times, and that
// is repeated: even with the two threads writing at once, one such round went unreported in 30
// runs, so there are 20 of them (TSan reports the pair of statements once).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <cstdio>

int main() {
  volatile long hits = 0;  // shared by both threads, unprotected: the race TSan must report
  constexpr int kRounds = 20, kWrites = 20000;
  int overlapped = 0;
  tbb::task_arena arena(2);
  for (int round = 0; round < kRounds; ++round) {
    std::atomic<int> arrived{0};
    std::atomic<bool> alone{false};
    arena.execute([&] {
      tbb::parallel_for(
          tbb::blocked_range<int>(0, 2, 1),
          [&](const tbb::blocked_range<int>&) {
            // The rendezvous: each task waits (up to 10 s) until the other one runs too.
            arrived.fetch_add(1, std::memory_order_relaxed);
            const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
            while (arrived.load(std::memory_order_relaxed) < 2) {
              if (std::chrono::steady_clock::now() > deadline) {
                alone.store(true, std::memory_order_relaxed);  // one thread ran both tasks
                break;
              }
            }
            for (int i = 0; i < kWrites; ++i)
              hits = hits + 1;
          },
          tbb::simple_partitioner());
    });
    if (!alone.load()) ++overlapped;
  }
  std::printf("hits %ld of %d, %d of %d rounds overlapped\n", static_cast<long>(hits),
              2 * kRounds * kWrites, overlapped, kRounds);
  return 0;
}
