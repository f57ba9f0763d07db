// Skipping a test case honestly. A case that cannot run here (a fixture of ../shared is absent,
// the machine has CUDA where the case checks the CPU-only error) calls HCP_SKIP(reason): the case
// ends, and the test binary exits 77 when no case failed, which ctest reports as Skipped, never
// as Passed. HCP_SKIP_UNLESS_CI(reason) is for fixtures and tools CI always has: under CI=true
// it fails the case instead (a CI run that silently checked nothing would be green).
#pragma once

#include <catch2/catch.hpp>
#include <cstdlib>
#include <ostream>
#include <string>
#include <vector>

namespace hcp::test {

/// "<test case>: <reason>" for every case skipped in this run, in order.
inline std::vector<std::string>& skipped_cases() {
  static std::vector<std::string> cases;
  return cases;
}

inline void record_skip(const std::string& reason) {
  skipped_cases().push_back(Catch::getResultCapture().getCurrentTestName() + ": " + reason);
}

/// CI=true, as .ci/run's machines set it.
inline bool running_in_ci() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && std::string(ci) == "true";
}

/// The exit code for a run without failures: 77 (ctest's SKIP_RETURN_CODE) and one
/// "SKIPPED:" line per skipped case when any was skipped, else 0.
inline int report_skips(std::ostream& out) {
  for (const auto& line : skipped_cases()) out << "SKIPPED: " << line << "\n";
  return skipped_cases().empty() ? 0 : 77;
}

}  // namespace hcp::test

#define HCP_SKIP(reason)              \
  do {                                \
    ::hcp::test::record_skip(reason); \
    WARN("SKIPPED: " << (reason));    \
    return;                           \
  } while (false)

#define HCP_SKIP_UNLESS_CI(reason)                                                   \
  do {                                                                               \
    if (::hcp::test::running_in_ci())                                                \
      FAIL((reason) << " (CI=true: a fixture or tool that CI provides is missing)"); \
    HCP_SKIP(reason);                                                                \
  } while (false)
