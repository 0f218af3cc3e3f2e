#pragma once
// Helpers for the CLI tests: run the real sluice binary (SLUICE_EXE) through the shell and
// capture its exit code, stdout and stderr.

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace cli_test {

namespace fs = std::filesystem;

struct Result {
  int code = -1;
  std::string out;
  std::string err;
};

inline std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s)
    out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

/// A fresh, empty folder for one test; removed by the destructor.
class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : mPath(fs::temp_directory_path() /
              ("sluice_test_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(mPath);
    fs::create_directories(mPath);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(mPath, ec);
  }
  const fs::path& path() const { return mPath; }

 private:
  fs::path mPath;
};

/// Runs `sluice <args>` in `cwd` (args are passed to the shell as written).
inline Result runSluice(const std::string& args, const fs::path& cwd) {
  const fs::path outFile = cwd / ".stdout.txt";
  const fs::path errFile = cwd / ".stderr.txt";
  const std::string command = "cd " + quote(cwd.string()) + " && " + quote(SLUICE_EXE) + " " +
                              args + " >" + quote(outFile.string()) + " 2>" +
                              quote(errFile.string()) + " </dev/null";
  const int status = std::system(command.c_str());
  Result r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = readFile(outFile);
  r.err = readFile(errFile);
  fs::remove(outFile);
  fs::remove(errFile);
  return r;
}

inline std::string sourcePath(const std::string& relative) {
  return (fs::path(SLUICE_SOURCE_DIR) / relative).string();
}

}  // namespace cli_test
