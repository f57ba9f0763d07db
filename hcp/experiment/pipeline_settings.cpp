#include "hcp/experiment/pipeline_settings.h"

#include <yaml-cpp/yaml.h>

#include <set>

namespace hcp::experiment {
namespace {

std::string flow_text(const YAML::Node& node) {
  YAML::Emitter out;
  out << YAML::Flow << node;
  return out.c_str();
}

// Leaves (scalars, sequences) of nested mappings under dotted paths.
bool flatten(const YAML::Node& node, const std::string& prefix,
             std::vector<std::pair<std::string, std::string>>& out) {
  if (!node.IsMap()) return false;
  for (const auto& item : node) {
    if (!item.first.IsScalar() || item.first.Scalar().empty()) return false;
    const std::string key = prefix.empty() ? item.first.Scalar() : prefix + "." + item.first.Scalar();
    if (item.second.IsMap()) {
      if (!flatten(item.second, key, out)) return false;
    } else if (item.second.IsScalar() || item.second.IsSequence()) {
      out.emplace_back(key, flow_text(item.second));
    } else {
      return false;  // null: a key without a value
    }
  }
  return true;
}

YAML::Node parse_value(const std::string& text) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception&) {
    return YAML::Node(text);
  }
}

}  // namespace

std::vector<std::string> OverrideSet::as_overrides() const {
  std::vector<std::string> out;
  for (const auto& [key, value] : entries) out.push_back(key + "=" + value);
  return out;
}

namespace detail {

bool decode_override_set(const YAML::Node& node, OverrideSet& out) {
  if (!node || node.IsNull()) {
    out = {};
    return true;
  }
  OverrideSet parsed;
  if (!flatten(node, "", parsed.entries)) return false;
  out = std::move(parsed);
  return true;
}

YAML::Node encode_override_set(const OverrideSet& set) {
  YAML::Node node(YAML::NodeType::Map);
  for (const auto& [key, value] : set.entries) node[key] = parse_value(value);
  node.SetStyle(YAML::EmitterStyle::Flow);
  return node;
}

bool decode_named_set(const YAML::Node& node, std::string& name, OverrideSet& set) {
  if (!node || !node.IsMap()) return false;
  for (const auto& item : node) {
    const std::string key = item.first.IsScalar() ? item.first.Scalar() : "";
    if (key != "name" && key != "set") return false;
  }
  const YAML::Node n = node["name"];
  if (!n || !n.IsScalar() || n.Scalar().empty()) return false;
  name = n.Scalar();
  return decode_override_set(node["set"], set);
}

YAML::Node encode_named_set(const std::string& name, const OverrideSet& set) {
  YAML::Node node(YAML::NodeType::Map);
  node["name"] = name;
  node["set"] = encode_override_set(set);
  node.SetStyle(YAML::EmitterStyle::Flow);
  return node;
}

bool decode_sweep(const YAML::Node& node, SweepSpec& out) {
  if (!node || node.IsNull()) {
    out = {};
    return true;
  }
  std::vector<std::pair<std::string, std::string>> leaves;
  if (!flatten(node, "", leaves)) return false;
  SweepSpec parsed;
  for (const auto& [key, text] : leaves) {
    if (key == "method") {
      parsed.method = parse_value(text).Scalar();
      continue;
    }
    // The same key twice (a file's `a.b: [...]` merged with an override `sweep.a.b=[...]`): the
    // later one, the override, wins.
    const YAML::Node values = parse_value(text);
    if (!values.IsSequence() || values.size() == 0) return false;
    if (!parsed.key.empty() && parsed.key != key) return false;
    parsed.key = key;
    parsed.values.clear();
    for (const YAML::Node& v : values) parsed.values.push_back(flow_text(v));
  }
  if (parsed.key.empty() && !parsed.method.empty()) return false;
  out = std::move(parsed);
  return true;
}

YAML::Node encode_sweep(const SweepSpec& sweep) {
  YAML::Node node(YAML::NodeType::Map);
  if (sweep.empty()) return node;
  if (!sweep.method.empty()) node["method"] = sweep.method;
  YAML::Node values(YAML::NodeType::Sequence);
  for (const auto& v : sweep.values) values.push_back(parse_value(v));
  values.SetStyle(YAML::EmitterStyle::Flow);
  node[sweep.key] = values;
  return node;
}

}  // namespace detail
}  // namespace hcp::experiment
