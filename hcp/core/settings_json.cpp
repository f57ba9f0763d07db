#include "hcp/core/settings_json.h"

#include <cstdint>
#include <string>

namespace hcp {
namespace {

// A YAML scalar as the JSON value it reads as: integer, number, boolean, else string.
nlohmann::json scalar_json(const YAML::Node& node) {
  std::int64_t i = 0;
  double d = 0;
  bool b = false;
  if (detail::decode_int64(node, i)) return i;
  if (detail::decode_double(node, d)) return d;
  if (detail::decode_bool(node, b)) return b;
  return node.Scalar();
}

}  // namespace

nlohmann::json yaml_to_json(const YAML::Node& node) {
  if (node.IsMap()) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& item : node) out[item.first.Scalar()] = yaml_to_json(item.second);
    return out;
  }
  if (node.IsSequence()) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& item : node) out.push_back(yaml_to_json(item));
    return out;
  }
  if (node.IsScalar()) return scalar_json(node);
  return nullptr;
}

}  // namespace hcp
