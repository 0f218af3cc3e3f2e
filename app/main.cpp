// The sluice executable: everything lives in sluice::app so tests can link it.
#include <csignal>
#include <exception>
#include <iostream>

#include "app/cli.h"

int main(int argc, char** argv) {
  // A file size limit (ulimit -f) would kill the process with SIGXFSZ mid-write; ignored, the
  // write fails with EFBIG and the run reports it like a full disk (exit 2, files intact).
  std::signal(SIGXFSZ, SIG_IGN);
  try {
    return sluice::app::runCli(argc, argv, std::cout, std::cerr);
  } catch (const std::exception& e) {  // runCli catches everything it knows; this is a backstop
    std::cerr << "sluice: error: " << e.what() << '\n';
    return sluice::app::kExitFailure;
  } catch (...) {
    std::cerr << "sluice: error: unknown failure\n";
    return sluice::app::kExitFailure;
  }
}
