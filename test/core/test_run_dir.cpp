// Run folders: runs/<YYYY-MM-DD>/<HH-MM-SS>_<name>/, unique even within one second.
#include <catch2/catch.hpp>

#include <ctime>

#include "hcp/core/run_dir.h"
#include "test/support/temp_dir.h"

TEST_CASE("run folders are dated, named and unique", "[run_dir]") {
  hcp::test::TempDir dir;
  hcp::RunDirSettings settings;
  settings.root = (dir.path() / "runs").string();
  std::tm when{};
  when.tm_year = 2026 - 1900;
  when.tm_mon = 11;
  when.tm_mday = 14;
  when.tm_hour = 9;
  when.tm_min = 5;
  when.tm_sec = 7;
  when.tm_isdst = -1;
  const auto t = std::chrono::system_clock::from_time_t(std::mktime(&when));

  const hcp::RunDir first = hcp::create_run_dir(settings, "quick start/1", t);
  CHECK(first.path == dir.path() / "runs" / "2026-12-14" / "09-05-07_quick_start_1");
  CHECK(std::filesystem::is_directory(first.path));
  CHECK(first.config().filename() == "config.yaml");
  CHECK(first.log().filename() == "log.txt");
  CHECK(first.metrics().filename() == "metrics.csv");

  const hcp::RunDir second = hcp::create_run_dir(settings, "quick start/1", t);
  CHECK(second.path == dir.path() / "runs" / "2026-12-14" / "09-05-07_quick_start_1_2");
}
