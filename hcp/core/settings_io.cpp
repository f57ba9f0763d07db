#include "hcp/core/settings_io.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>

#include "hcp/core/error.h"
#include "hcp/core/text.h"

namespace hcp {

std::string describe_node(const YAML::Node& node) {
  if (!node) return "nothing";
  switch (node.Type()) {
    case YAML::NodeType::Map: return "a mapping";
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Null: return "nothing";
    default: return "'" + node.Scalar() + "'";
  }
}

namespace detail {

bool decode_int64(const YAML::Node& node, std::int64_t& out) {
  if (!node || !node.IsScalar() || node.Scalar().empty()) return false;
  const std::string& s = node.Scalar();
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (errno != 0 || end != s.c_str() + s.size()) return false;
  out = v;
  return true;
}

bool decode_uint64(const YAML::Node& node, std::uint64_t& out) {
  if (!node || !node.IsScalar() || node.Scalar().empty() || node.Scalar()[0] == '-') return false;
  const std::string& s = node.Scalar();
  errno = 0;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
  if (errno != 0 || end != s.c_str() + s.size()) return false;
  out = v;
  return true;
}

bool decode_double(const YAML::Node& node, double& out) {
  if (!node || !node.IsScalar() || node.Scalar().empty()) return false;
  const std::string& s = node.Scalar();
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  // Finite values only: "nan", "inf" and YAML's ".inf" are rejected, as is trailing text.
  if (errno == ERANGE || end != s.c_str() + s.size() || !std::isfinite(v)) return false;
  out = v;
  return true;
}

bool decode_bool(const YAML::Node& node, bool& out) {
  if (!node || !node.IsScalar()) return false;
  const std::string& s = node.Scalar();
  if (s == "true" || s == "True" || s == "TRUE") {
    out = true;
    return true;
  }
  if (s == "false" || s == "False" || s == "FALSE") {
    out = false;
    return true;
  }
  return false;
}

std::string format_double(double value) {
  // Shortest text that reads back to the same double, with ".0" so that it still reads as a real.
  char buffer[40];
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof buffer, "%.*g", precision, value);
    if (std::strtod(buffer, nullptr) == value) break;
  }
  std::string text(buffer);
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

std::string plural(const std::string& description) {
  if (description.rfind("an ", 0) == 0) return description.substr(3) + "s";
  if (description.rfind("a ", 0) == 0) return description.substr(2) + "s";
  return "values (" + description + ")";
}

}  // namespace detail

SettingsReader::SettingsReader(const Config& config)
    : SettingsReader(config, config.root(), std::string()) {}

SettingsReader::SettingsReader(const Config& config, YAML::Node node, std::string path)
    : config_(&config), node_(std::move(node)), path_(std::move(path)) {}

std::string SettingsReader::full_path(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

YAML::Node SettingsReader::child(const char* key) const {
  const YAML::Node& node = node_;
  return node[key];
}

void SettingsReader::fail(const std::string& key, const std::string& message, bool at_parent) const {
  const Origin origin = config_->origin_of(at_parent ? path_ : full_path(key));
  throw ConfigError(origin.str() + ": " + full_path(key) + ": " + message);
}

void SettingsReader::finish() const {
  for (const auto& item : node_) {
    const std::string key = item.first.Scalar();
    if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
    const std::string guess = closest_match(key, known_);
    const std::string hint = !guess.empty() ? " (did you mean '" + full_path(guess) + "'?)"
                             : known_.empty() ? std::string(" (this section takes no keys)")
                                              : " (valid keys: " + join(known_, ", ") + ")";
    const Origin origin = config_->origin_of(full_path(key));
    throw ConfigError(origin.str() + ": unknown key '" + full_path(key) + "'" + hint);
  }
}

std::vector<std::string> SettingsReader::unknown_keys() const {
  std::vector<std::string> out;
  for (const auto& item : node_) {
    const std::string key = item.first.Scalar();
    if (std::find(known_.begin(), known_.end(), key) == known_.end()) out.push_back(key);
  }
  return out;
}

void SettingsReader::check_range(const char* key, double value, const Rule& rule) const {
  const auto text = [](double v) {
    std::string s = detail::format_double(v);
    if (s.size() > 2 && s.compare(s.size() - 2, 2, ".0") == 0) s.resize(s.size() - 2);
    return s;
  };
  const bool low = rule.lower() && value < *rule.lower();
  const bool high = rule.upper() && value > *rule.upper();
  if (!low && !high) return;
  std::string expected;
  if (rule.lower() && rule.upper()) {
    expected = "between " + text(*rule.lower()) + " and " + text(*rule.upper());
  } else if (rule.lower()) {
    expected = ">= " + text(*rule.lower());
  } else {
    expected = "<= " + text(*rule.upper());
  }
  fail(key, "value " + text(value) + " is out of range (expected " + expected + ")");
}

void SettingsReader::check_choice(const char* key, const std::string& value, const Rule& rule) const {
  const auto& choices = rule.choices();
  if (choices.empty() || std::find(choices.begin(), choices.end(), value) != choices.end()) return;
  fail(key, "expected one of " + join(choices, ", ") + ", got '" + value + "'" +
                did_you_mean(value, choices));
}

std::string yaml_text(const YAML::Node& node) {
  YAML::Emitter out;
  out << node;
  return std::string(out.c_str()) + "\n";
}

}  // namespace hcp
