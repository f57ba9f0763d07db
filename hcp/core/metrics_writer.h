// metrics.csv of a run folder: one row per call, columns in first-seen order (a metric that first
// appears later adds a column; earlier rows leave it empty). The file is rewritten atomically on
// every append, so a reader (or a crash) never sees a half-written row.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "hcp/core/metric.h"

namespace hcp {

class MetricsWriter {
 public:
  /// An empty path keeps the rows in memory only (the ranks other than 0 of a data-parallel run).
  explicit MetricsWriter(std::filesystem::path path);

  /// Adds one row and rewrites the file. Non-finite values are written as "nan"/"inf" as they are:
  /// a NaN loss must stay visible.
  void append(const std::vector<Metric>& row);

  /// Resuming a run: loads the existing file's rows whose `column` value is <= max_value
  /// (later rows were written after the checkpoint being resumed and are dropped).
  /// A missing file is fine (no rows).
  void restore(const std::string& column, double max_value);

  const std::vector<std::string>& columns() const { return columns_; }
  std::size_t rows() const { return rows_.size(); }

 private:
  std::filesystem::path path_;
  std::vector<std::string> columns_;
  std::vector<std::vector<std::string>> rows_;  ///< cells aligned with columns_ (may be shorter)
};

}  // namespace hcp
