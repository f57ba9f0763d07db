// Checks shared by the CLI tests.
#pragma once

#include <catch2/catch.hpp>
#include <sstream>
#include <string>
#include <vector>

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
  std::istringstream lines(csv_text);
  std::string line, header, out;
  std::getline(lines, header);
  std::vector<std::string> names;
  std::istringstream h(header);
  for (std::string cell; std::getline(h, cell, ',');) names.push_back(cell);
  while (std::getline(lines, line)) {
    std::istringstream l(line);
    std::string cell;
    for (std::size_t i = 0; std::getline(l, cell, ','); ++i) {
      const std::string& n = i < names.size() ? names[i] : "";
      if (n.find("ms") == std::string::npos && n.find("episode_s") == std::string::npos) {
        out += cell + ",";
      }
    }
    out += "\n";
  }
  return out;
}

}  // namespace hcp::test
