// The sluice executable: everything lives in sluice::app so tests can link it.
#include <exception>
#include <iostream>

#include "app/cli.h"

int main(int argc, char** argv) {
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
