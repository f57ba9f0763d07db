#include "hcp/eval/metrics_csv.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>

#include "hcp/core/error.h"

namespace hcp::eval {
namespace {

/// Splits on every comma: "a,,b" has three cells, "a," two (the last empty), as written by
/// MetricsWriter::append.
std::vector<std::string> split_cells(const std::string& line) {
  std::vector<std::string> cells(1);
  for (const char c : line) {
    if (c == ',') {
      cells.emplace_back();
    } else {
      cells.back() += c;
    }
  }
  return cells;
}

std::string trimmed(const std::string& text) {
  const size_t first = text.find_first_not_of(" \t");
  if (first == std::string::npos) return "";
  const size_t last = text.find_last_not_of(" \t");
  return text.substr(first, last - first + 1);
}

/// A cell's value: NaN when empty; strtod reads numbers and "nan", "inf", "-inf". False when the
/// cell is not a number.
bool parse_cell(const std::string& raw, double& value) {
  const std::string text = trimmed(raw);
  if (text.empty()) {
    value = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  char* end = nullptr;
  value = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size();
}

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) out += (i ? ", " : "") + names[i];
  return out;
}

}  // namespace

bool MetricsTable::has(const std::string& name) const {
  return std::find(columns.begin(), columns.end(), name) != columns.end();
}

std::vector<double> MetricsTable::column(const std::string& name) const {
  const auto it = std::find(columns.begin(), columns.end(), name);
  if (it == columns.end()) {
    const std::string where = source.empty() ? std::string("metrics") : source.string();
    throw Error(where + ": no column '" + name + "' (columns: " + joined(columns) + ")");
  }
  const size_t index = static_cast<size_t>(it - columns.begin());
  std::vector<double> values;
  values.reserve(rows.size());
  for (const auto& row : rows) values.push_back(row[index]);
  return values;
}

MetricsTable read_metrics_csv(const std::filesystem::path& path) {
  const std::string where = path.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw Error(where + ": no such metrics file");
  }
  std::ifstream in(path);
  if (!in) throw Error(where + ": cannot open: " + std::strerror(errno));

  MetricsTable table;
  table.source = path;
  std::string line;
  int line_number = 0;
  const auto next_line = [&]() -> bool {
    if (!std::getline(in, line)) return false;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  };

  // The header: the first non-blank line.
  bool have_header = false;
  while (next_line()) {
    if (trimmed(line).empty()) continue;
    for (const std::string& name : split_cells(line)) table.columns.push_back(trimmed(name));
    have_header = true;
    break;
  }
  if (!have_header) throw Error(where + ": empty file (no header row)");

  while (next_line()) {
    if (trimmed(line).empty()) continue;
    const std::vector<std::string> cells = split_cells(line);
    if (cells.size() > table.columns.size()) {
      throw Error(where + ": line " + std::to_string(line_number) + ": " +
                  std::to_string(cells.size()) + " cells, but the header has " +
                  std::to_string(table.columns.size()) + " columns");
    }
    std::vector<double> row(table.columns.size(), std::numeric_limits<double>::quiet_NaN());
    for (size_t i = 0; i < cells.size(); ++i) {
      if (!parse_cell(cells[i], row[i])) {
        throw Error(where + ": line " + std::to_string(line_number) + ": column '" +
                    table.columns[i] + "': '" + trimmed(cells[i]) + "' is not a number");
      }
    }
    table.rows.push_back(std::move(row));
  }
  if (in.bad()) throw Error(where + ": read error at line " + std::to_string(line_number + 1));
  return table;
}

}  // namespace hcp::eval
