#include "hcp/core/metrics_writer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>

#include <fstream>
#include <sstream>

#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"

namespace hcp {
namespace {

std::string cell(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.10g", value);
  return buffer;
}

}  // namespace

MetricsWriter::MetricsWriter(std::filesystem::path path) : path_(std::move(path)) {}

void MetricsWriter::restore(const std::string& column, double max_value) {
  std::ifstream in(path_);
  if (!in) return;
  const auto split = [](const std::string& line) {
    std::vector<std::string> cells;
    std::stringstream stream(line);
    for (std::string cell; std::getline(stream, cell, ',');) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    return cells;
  };
  std::string line;
  if (!std::getline(in, line)) return;
  columns_ = split(line);
  const auto it = std::find(columns_.begin(), columns_.end(), column);
  if (it == columns_.end()) throw Error(path_.string() + ": no column '" + column + "' to resume by");
  const size_t key = static_cast<size_t>(it - columns_.begin());
  rows_.clear();
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<std::string> cells = split(line);
    if (key < cells.size() && !cells[key].empty() && std::stod(cells[key]) <= max_value) {
      rows_.push_back(std::move(cells));
    }
  }
}

void MetricsWriter::append(const std::vector<Metric>& row) {
  std::vector<std::string> cells(columns_.size());
  for (const auto& metric : row) {
    auto it = std::find(columns_.begin(), columns_.end(), metric.name);
    if (it == columns_.end()) {
      columns_.push_back(metric.name);
      cells.emplace_back();
      it = columns_.end() - 1;
    }
    cells[static_cast<size_t>(it - columns_.begin())] = cell(metric.value);
  }
  rows_.push_back(std::move(cells));
  if (path_.empty()) return;
  write_file_atomic(path_, [&](std::ostream& out) {
    for (size_t i = 0; i < columns_.size(); ++i) out << (i ? "," : "") << columns_[i];
    out << "\n";
    for (const auto& r : rows_) {
      for (size_t i = 0; i < columns_.size(); ++i) {
        out << (i ? "," : "") << (i < r.size() ? r[i] : std::string());
      }
      out << "\n";
    }
  });
}

}  // namespace hcp
