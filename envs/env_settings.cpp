#include "envs/env_settings.h"

#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/settings_json.h"

namespace hcp::envs {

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
  return settings_to_json(settings).dump();
}

}  // namespace hcp::envs
