// The progress reporter: content of a line, plain-mode throttling, terminal mode redraws.
#include <catch2/catch.hpp>

#include <sstream>

#include "hcp/core/progress.h"

namespace {
struct FakeClock {
  double t = 0.0;
  std::function<double()> fn() {
    return [this] { return t; };
  }
  /// Settings that read this clock, in terminal or plain mode.
  hcp::ProgressSettings settings(bool terminal) {
    hcp::ProgressSettings s;
    s.terminal = terminal;
    s.clock = fn();
    return s;
  }
};
}  // namespace

TEST_CASE("a progress line shows done/total, rate, ETA and the latest metrics", "[progress]") {
  std::ostringstream out;
  FakeClock clock;
  hcp::ProgressReporter progress("train", 1000, out, clock.settings(false));
  CHECK(progress.format(250, 10.0, {{"loss", 0.0123}}) ==
        "train 250/1000 25% | 25 it/s | ETA 30s | loss 0.0123");
  CHECK(progress.format(1000, 125.0, {}) == "train 1000/1000 100% | 8 it/s | 2m05s");
  CHECK(hcp::format_duration(3725) == "1h02m");
}

TEST_CASE("plain mode prints the first line, then at most one per interval, then the last",
          "[progress]") {
  std::ostringstream out;
  FakeClock clock;
  hcp::ProgressSettings settings = clock.settings(false);
  settings.plain_interval_s = 10.0;
  {
    hcp::ProgressReporter progress("rollouts", 100, out, settings);
    for (int i = 1; i <= 100; ++i) {
      clock.t = i * 0.5;  // 50 s in all -> lines at 0.5 s, 10.5 s, 20.5 s, 30.5 s, 40.5 s
      progress.update(i);
    }
  }  // the destructor prints the final line
  const std::string text = out.str();
  CHECK(std::count(text.begin(), text.end(), '\n') == 6);
  CHECK(text.find('\r') == std::string::npos);
  CHECK_THAT(text, Catch::EndsWith("rollouts 100/100 100% | 2 it/s | 50s\n"));
}

TEST_CASE("terminal mode redraws one line in place", "[progress]") {
  std::ostringstream out;
  FakeClock clock;
  hcp::ProgressReporter progress("steps", 3, out, clock.settings(true));
  for (int i = 1; i <= 3; ++i) {
    clock.t = i;
    progress.update(i);
  }
  progress.finish();
  const std::string text = out.str();
  CHECK(std::count(text.begin(), text.end(), '\n') == 1);  // only the final line ends
  CHECK(std::count(text.begin(), text.end(), '\r') == 4);
}
