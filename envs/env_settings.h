// The `env:` section of an experiment: which environment, and the settings section of each
// registered kind (env.avoiding, env.pusht, ...), owned by the env's own folder.
#pragma once

#include <any>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "hcp/core/settings_io.h"

namespace hcp::envs {

/// The sections of the registered env types (`env.<type>`): each a settings struct that the
/// env's own folder defines and registers (register_env_section). Every registered type's
/// section is read and written, whichever env.type is, as configs list them side by side.
class EnvSections {
 public:
  /// The section of `type` as T, or T's defaults when it holds none (or another struct).
  template <class T>
  const T& get(const std::string& type) const {
    const auto it = values_.find(type);
    const T* held = it == values_.end() ? nullptr : std::any_cast<T>(&it->second);
    static const T defaults{};
    return held ? *held : defaults;
  }
  /// The section of `type` as T to change in place (T's defaults first when it holds none).
  template <class T>
  T& get(const std::string& type) {
    std::any& value = values_[type];
    if (!std::any_cast<T>(&value)) value = T{};
    return *std::any_cast<T>(&value);
  }
  std::map<std::string, std::any>& values() { return values_; }

 private:
  std::map<std::string, std::any> values_;
};

struct EnvSettings {
  std::string type = "avoiding";  ///< registered env type (envs/env_registry.h)
  EnvSections sections;           ///< env.<type> for every registered type

  /// The section of env type `type` (e.g. section<avoiding::AvoidingSettings>("avoiding")).
  template <class T>
  const T& section(const std::string& type) const { return sections.get<T>(type); }
  template <class T>
  T& section(const std::string& type) { return sections.get<T>(type); }
};

/// How the registry reads and writes one type's section (built by register_env_section).
struct EnvSectionCodec {
  std::function<std::any()> defaults;
  std::function<void(SettingsReader&, const char*, std::any&)> read;
  std::function<void(SettingsWriter&, const char*, std::any&)> write;
};

/// Adds (or replaces) the codec of `type`'s section.
void add_env_section(const std::string& type, EnvSectionCodec codec);

/// Registers `Settings` (a visit_fields struct) as the section env.<type>; the env's
/// register_<name>() calls it, in builds with and without the env's simulator.
template <class Settings>
void register_env_section(const std::string& type) {
  EnvSectionCodec codec;
  codec.defaults = [] { return std::any(Settings{}); };
  codec.read = [](SettingsReader& r, const char* key, std::any& value) {
    if (!std::any_cast<Settings>(&value)) value = Settings{};
    r.section(key, *std::any_cast<Settings>(&value));
  };
  codec.write = [](SettingsWriter& w, const char* key, std::any& value) {
    if (!std::any_cast<Settings>(&value)) value = Settings{};
    w.section(key, *std::any_cast<Settings>(&value));
  };
  add_env_section(type, std::move(codec));
}

/// The sections of every registered type, in type order (register_builtin_envs() first).
void visit_env_sections(SettingsReader& reader, EnvSettings& settings);
void visit_env_sections(SettingsWriter& writer, EnvSettings& settings);

template <class V>
void visit_fields(V& v, EnvSettings& s) {
  v.field("type", s.type);  // checked against the registry, which knows what this build has
  visit_env_sections(v, s);
}

/// Parses the `env:` section of `yaml_text` (a mapping; other top-level keys are ignored) with
/// `overrides` ("env.avoiding.max_steps=300") applied. An empty text gives the defaults.
/// Throws ConfigError naming `source`, the line and the key.
EnvSettings parse_env_settings(const std::string& yaml_text, const std::string& source,
                               const std::vector<std::string>& overrides = {});

/// What a stage that runs env.type reads of the env section, as YAML text: `type` and the
/// section of that type only, so that another type's section, a newly registered type or a
/// changed default of another env leaves the text, and the stage keys built from it
/// (experiment/pipeline.cpp), unchanged.
std::string env_key_yaml(const EnvSettings& settings);

/// The settings as a JSON object text ({"type": ..., "avoiding": {...}}), every field present;
/// parse_env_settings("{\"env\": " + json + "}") reads it back.
std::string env_settings_json(const EnvSettings& settings);

}  // namespace hcp::envs
