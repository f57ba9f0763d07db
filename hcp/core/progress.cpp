#include "hcp/core/progress.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

namespace hcp {

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long s = std::lround(seconds);
  char buffer[32];
  if (s >= 3600) {
    std::snprintf(buffer, sizeof buffer, "%ldh%02ldm", s / 3600, (s % 3600) / 60);
  } else if (s >= 60) {
    std::snprintf(buffer, sizeof buffer, "%ldm%02lds", s / 60, s % 60);
  } else {
    std::snprintf(buffer, sizeof buffer, "%lds", s);
  }
  return buffer;
}

std::string format_metric_value(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.4g", value);
  return buffer;
}

ProgressReporter::ProgressReporter(std::string label, std::int64_t total, ProgressSettings settings)
    : ProgressReporter(std::move(label), total, std::cerr, std::move(settings)) {}

ProgressReporter::ProgressReporter(std::string label, std::int64_t total, std::ostream& out,
                                   ProgressSettings settings)
    : label_(std::move(label)), total_(total), out_(&out), settings_(std::move(settings)) {
  if (settings_.terminal) {
    terminal_ = *settings_.terminal;
  } else {
    terminal_ = (&out == &std::cerr && ::isatty(STDERR_FILENO)) ||
                (&out == &std::cout && ::isatty(STDOUT_FILENO));
  }
  start_s_ = now();
}

ProgressReporter::~ProgressReporter() {
  try {
    finish();
  } catch (...) {  // never throw from a destructor
  }
}

double ProgressReporter::now() const {
  if (settings_.clock) return settings_.clock();
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

std::string ProgressReporter::format(std::int64_t done, double elapsed_s,
                                     const std::vector<Metric>& latest) const {
  std::string line = label_ + " " + std::to_string(done);
  if (total_ > 0) {
    line += "/" + std::to_string(total_) + " " +
            std::to_string(static_cast<int>(100.0 * static_cast<double>(done) / total_)) + "%";
  }
  const double rate = elapsed_s > 0 ? static_cast<double>(done) / elapsed_s : 0.0;
  line += " | " + format_metric_value(rate) + " it/s";
  if (total_ > 0 && done < total_) {
    line += " | ETA " + (rate > 0 ? format_duration((total_ - done) / rate) : std::string("?"));
  } else {
    line += " | " + format_duration(elapsed_s);
  }
  if (!latest.empty()) {
    line += " |";
    for (const auto& metric : latest) line += " " + metric.name + " " + format_metric_value(metric.value);
  }
  return line;
}

void ProgressReporter::update(std::int64_t done, const std::vector<Metric>& latest) {
  done_ = done;
  if (!latest.empty()) latest_ = latest;
  const double t = now();
  if (terminal_) {
    // Redraw at most ~10 times a second.
    if (last_print_s_ >= 0 && t - last_print_s_ < 0.1 && done < total_) return;
    *out_ << "\r\033[2K" << format(done, t - start_s_, latest_) << std::flush;
  } else {
    const bool first = last_print_s_ < 0;
    if (!first && t - last_print_s_ < settings_.plain_interval_s) return;
    *out_ << format(done, t - start_s_, latest_) << "\n" << std::flush;
    printed_done_ = done;
  }
  last_print_s_ = t;
}

void ProgressReporter::finish() {
  if (finished_) return;
  finished_ = true;
  const std::string line = format(done_, now() - start_s_, latest_);
  if (terminal_) {
    *out_ << "\r\033[2K" << line << "\n" << std::flush;
  } else if (printed_done_ != done_) {  // the last plain line may already show the final state
    *out_ << line << "\n" << std::flush;
  }
}

}  // namespace hcp
