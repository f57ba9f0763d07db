// Reading the metrics.csv files the trainers write (hcp/core/metrics_writer.h), for figures such as
// training curves: a header row of column names, then one row per append; cells are numbers as
// "%.10g", "nan"/"inf"/"-inf", or empty where a row has no value for that column. The writer
// never quotes, so neither does the reader.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace hcp::eval {

struct MetricsTable {
  std::filesystem::path source;           ///< the file read (for error messages); may be empty
  std::vector<std::string> columns;       ///< in the file's order
  std::vector<std::vector<double>> rows;  ///< columns.size() values each; NaN where empty

  /// All rows' values of `name`. Throws hcp::Error naming the available columns when missing.
  std::vector<double> column(const std::string& name) const;
  bool has(const std::string& name) const;
};

/// Throws hcp::Error "<path>: ..." for a missing or unreadable file, a file without a header, a
/// line with more cells than the header or a cell that is not a number (naming the line number,
/// 1-based, counting the header). Blank lines are skipped; a row shorter than the header is padded
/// with NaN; a trailing "\r" (CRLF files) is ignored.
MetricsTable read_metrics_csv(const std::filesystem::path& path);

}  // namespace hcp::eval
