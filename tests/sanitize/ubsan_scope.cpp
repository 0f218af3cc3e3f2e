// The scope of tests/sanitize/ubsan_ignorelist.txt, both ways. Mode "tbb" walks a oneTBB
// concurrent_hash_map past an empty bucket, which makes Debian's oneTBB static_cast its flag
// value 3 to a node pointer (the report the ignore list exempts): it must finish cleanly. Mode
// "own" does the same kind of downcast in this file: UBSan must still abort on it, so the
// ignore list has not switched the alignment check off for our code.
#include <tbb/concurrent_hash_map.h>

#include <cstdint>
#include <cstdio>
#include <cstring>

namespace {

struct Base {
  long mTag = 0;
};
struct Node : Base {
  long mValue = 0;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc == 2 && std::strcmp(argv[1], "tbb") == 0) {
    tbb::concurrent_hash_map<int, int> map;
    map.insert({0, 0});
    int count = 0;
    for (auto it = map.begin(); it != map.end(); ++it)
      ++count;
    std::printf("tbb: %d element(s)\n", count);
    return count == 1 ? 0 : 1;
  }
  if (argc == 2 && std::strcmp(argv[1], "own") == 0) {
    // A pointer value that is a flag, as oneTBB's: the cast alone is the undefined behaviour.
    volatile std::uintptr_t flag = 3;
    Base* base = reinterpret_cast<Base*>(flag);
    Node* node = static_cast<Node*>(base);
    std::printf("own: %p\n", static_cast<void*>(node));
    return 0;
  }
  std::fprintf(stderr, "usage: ubsan_scope tbb|own\n");
  return 2;
}
