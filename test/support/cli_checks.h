// Checks shared by the CLI tests.
#pragma once

#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "hcp/experiment/run_digest.h"
#include "test/support/run_process.h"

namespace hcp::test {

/// The error is one line "hcp: error: ..." and the last thing on stderr (log lines of the work
/// done before the failure may precede it); no stack trace, no abort message.
inline void check_one_line_error(const ProcessResult& r, const std::string& fragment) {
  INFO("stderr: " << r.err);
  REQUIRE(!r.err.empty());
  CHECK(r.err.back() == '\n');
  const std::string body = r.err.substr(0, r.err.size() - 1);
  const std::string last = body.substr(body.rfind('\n') == std::string::npos ? 0 : body.rfind('\n') + 1);
  CHECK_THAT(last, Catch::StartsWith("hcp: error: "));
  CHECK_THAT(last, Catch::Contains(fragment));
  size_t errors = 0;
  for (size_t at = r.err.find("hcp: error:"); at != std::string::npos; at = r.err.find("hcp: error:", at + 1)) ++errors;
  CHECK(errors == 1);
  CHECK(r.err.find("frame #") == std::string::npos);
  CHECK(r.err.find("terminate called") == std::string::npos);
}

/// results.csv (or sweep.csv) without the timing columns (ms_median, ms_p90, episode_s differ
/// run to run): the quality figures, row by row.
inline std::string quality_columns(const std::string& csv_text) {
  return hcp::experiment::results_quality_text(csv_text);
}

}  // namespace hcp::test
