// Progress of a long loop (training steps, rollouts, collection) on one line.
//
// On a terminal the line updates in place: "train 1200/5000 24% | 35.2 it/s | ETA 1m48s | loss 0.0123".
// When the output is not a terminal (CI logs, files), a plain line is printed at most every
// `plain_interval_s` seconds, plus the first and the final one, so logs stay short.
#pragma once

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "hcp/core/metric.h"

namespace hcp {

struct ProgressSettings {
  std::optional<bool> terminal;    ///< force terminal / plain mode; unset = detect on the stream
  double plain_interval_s = 10.0;  ///< plain mode: seconds between lines
  std::function<double()> clock;   ///< seconds, monotonic; unset = steady_clock (tests inject one)
};

class ProgressReporter {
 public:
  /// Reports to `out` (std::cerr by default: stdout stays for data output).
  ProgressReporter(std::string label, std::int64_t total, ProgressSettings settings = {});
  ProgressReporter(std::string label, std::int64_t total, std::ostream& out,
                   ProgressSettings settings = {});
  ~ProgressReporter();

  /// `done` steps of `total` are finished; `latest` are shown after the rate and ETA.
  void update(std::int64_t done, const std::vector<Metric>& latest = {});
  /// Prints the final state and ends the line (also called by the destructor).
  void finish();

  /// The text of one progress line (no control characters).
  std::string format(std::int64_t done, double elapsed_s, const std::vector<Metric>& latest) const;

 private:
  double now() const;

  std::string label_;
  std::int64_t total_;
  std::ostream* out_;
  ProgressSettings settings_;
  bool terminal_ = false;
  double start_s_ = 0.0;
  double last_print_s_ = -1.0;
  std::int64_t done_ = 0;
  std::vector<Metric> latest_;
  bool finished_ = false;
  std::int64_t printed_done_ = -1;  ///< `done` of the last complete line printed (plain mode)
};

/// "1h02m", "4m05s", "12s".
std::string format_duration(double seconds);

/// Compact number for progress lines and logs: 4 significant digits.
std::string format_metric_value(double value);

}  // namespace hcp
