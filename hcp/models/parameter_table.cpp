#include "hcp/models/parameter_table.h"

#include <algorithm>
#include <sstream>

namespace hcp::models {

std::string with_thousands_separators(int64_t value) {
  // Work on the magnitude as unsigned so that INT64_MIN does not overflow.
  const bool negative = value < 0;
  uint64_t magnitude = negative ? 0 - static_cast<uint64_t>(value) : static_cast<uint64_t>(value);
  std::string digits = std::to_string(magnitude);
  std::string out;
  const size_t n = digits.size();
  for (size_t i = 0; i < n; ++i) {
    if (i > 0 && (n - i) % 3 == 0) out.push_back(',');
    out.push_back(digits[i]);
  }
  return negative ? "-" + out : out;
}

std::string format_parameter_table(const std::vector<ParameterCount>& rows) {
  const std::string name_header = "component";
  const std::string count_header = "parameters";
  size_t name_width = name_header.size();
  size_t count_width = count_header.size();
  std::vector<std::string> counts;
  counts.reserve(rows.size());
  for (const ParameterCount& row : rows) {
    counts.push_back(with_thousands_separators(row.parameters));
    name_width = std::max(name_width, row.component.size());
    count_width = std::max(count_width, counts.back().size());
  }
  std::ostringstream out;
  auto line = [&](const std::string& name, const std::string& count) {
    out << name << std::string(name_width - name.size() + 2, ' ')
        << std::string(count_width - count.size(), ' ') << count << '\n';
  };
  line(name_header, count_header);
  for (size_t i = 0; i < rows.size(); ++i) line(rows[i].component, counts[i]);
  return out.str();
}

}  // namespace hcp::models
