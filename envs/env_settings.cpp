#include "envs/env_settings.h"

#include <nlohmann/json.hpp>

#include "hcp/core/config.h"
#include "hcp/core/error.h"

namespace hcp::envs {
namespace {

// A YAML scalar as the JSON value it reads as: integer, number, boolean, else string.
nlohmann::json scalar_json(const YAML::Node& node) {
  const std::string& text = node.Scalar();
  std::int64_t i = 0;
  double d = 0;
  bool b = false;
  if (detail::decode_int64(node, i)) return i;
  if (detail::decode_double(node, d)) return d;
  if (detail::decode_bool(node, b)) return b;
  return text;
}

nlohmann::json to_json(const YAML::Node& node) {
  if (node.IsMap()) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& item : node) out[item.first.Scalar()] = to_json(item.second);
    return out;
  }
  if (node.IsSequence()) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& item : node) out.push_back(to_json(item));
    return out;
  }
  if (node.IsScalar()) return scalar_json(node);
  return nullptr;
}

}  // namespace

EnvSettings parse_env_settings(const std::string& yaml_text, const std::string& source,
                               const std::vector<std::string>& overrides) {
  ConfigSearch search;
  search.use_environment = false;
  const Config config =
      load_config_text(yaml_text.empty() ? std::string("{}") : yaml_text, source, overrides, search);
  EnvSettings settings;
  SettingsReader reader(config);
  reader.section("env", settings);
  return settings;
}

std::string env_settings_json(const EnvSettings& settings) {
  // Keep the order of visit_fields: nlohmann's object sorts keys, which is fine for a record.
  return to_json(settings_to_yaml(settings)).dump();
}

}  // namespace hcp::envs
