// The honest-skip mechanism of test/support/skip.h: the exit code a run reports, and (through
// the ctest entries skip_probe_* in test/CMakeLists.txt) what a skipping case does to the whole
// process with and without CI=true.
#include <catch2/catch.hpp>
#include <sstream>

#include "test/support/skip.h"

TEST_CASE("a run without skips exits 0; with skips 77 and one SKIPPED line per case", "[support]") {
  auto& cases = hcp::test::skipped_cases();
  const auto saved = cases;
  cases.clear();
  std::ostringstream none;
  CHECK(hcp::test::report_skips(none) == 0);
  CHECK(none.str().empty());

  cases = {"case a: no fixture", "case b: no tool"};
  std::ostringstream two;
  CHECK(hcp::test::report_skips(two) == 77);
  CHECK(two.str() == "SKIPPED: case a: no fixture\nSKIPPED: case b: no tool\n");
  cases = saved;
}

// Run alone by the skip_probe_* ctest entries: skipped without CI=true, failed with it.
TEST_CASE("skip probe", "[.skip_probe]") {
  HCP_SKIP_UNLESS_CI("the probe's fixture is absent on purpose");
  FAIL("unreachable: HCP_SKIP_UNLESS_CI returns or fails");
}
