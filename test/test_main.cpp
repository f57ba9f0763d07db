// The Catch2 runner, with one addition: a run in which no case failed but some case called
// HCP_SKIP exits 77, so ctest reports it as Skipped instead of Passed (test/support/skip.h).
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>
#include <iostream>

#include "test/support/skip.h"

int main(int argc, char* argv[]) {
  const int failures = Catch::Session().run(argc, argv);
  if (failures != 0) return failures == 77 ? 1 : failures;  // 77 is reserved for skips
  return hcp::test::report_skips(std::cerr);
}
