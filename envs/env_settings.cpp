#include "envs/env_settings.h"

#include <mutex>

#include "envs/env_registry.h"

#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/settings_json.h"

namespace hcp::envs {

namespace {

struct SectionRegistry {
  std::mutex mutex;
  std::map<std::string, EnvSectionCodec> codecs;
};

SectionRegistry& sections() {
  static SectionRegistry instance;
  return instance;
}

std::map<std::string, EnvSectionCodec> registered_sections() {
  register_builtin_envs();
  SectionRegistry& r = sections();
  std::lock_guard<std::mutex> lock(r.mutex);
  return r.codecs;
}

}  // namespace

void add_env_section(const std::string& type, EnvSectionCodec codec) {
  SectionRegistry& r = sections();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.codecs[type] = std::move(codec);
}

void visit_env_sections(SettingsReader& reader, EnvSettings& settings) {
  for (const auto& [type, codec] : registered_sections()) {
    codec.read(reader, type.c_str(), settings.sections.values()[type]);
  }
}

void visit_env_sections(SettingsWriter& writer, EnvSettings& settings) {
  for (const auto& [type, codec] : registered_sections()) {
    codec.write(writer, type.c_str(), settings.sections.values()[type]);
  }
}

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
