// The `env:` section of an experiment: which environment, and the settings section of each
// registered kind (env.avoiding, env.pusht, ...), owned by the env's own folder.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "hcp/core/settings_io.h"
#include "hcp/core/typed_sections.h"

namespace hcp::envs {

struct EnvSettings {
  std::string type = "avoiding";  ///< registered env type (envs/env_registry.h)
  /// env.<type> for every registered type (hcp/core/typed_sections.h): each a settings struct
  /// that the env's own folder defines and registers (register_env_section). Every registered
  /// type's section is read and written, whichever env.type is, as configs list them side by side.
  TypedSections sections;

  /// The section of env type `type` (e.g. section<avoiding::AvoidingSettings>("avoiding")).
  template <class T>
  const T& section(const std::string& type) const { return sections.get<T>(type); }
  template <class T>
  T& section(const std::string& type) { return sections.get<T>(type); }
};

/// The section structs of the env types: the registry's (register_builtin_envs() first).
SectionTypes env_section_types();
/// Adds `type`'s section struct to the registry's (through register_env_section).
void add_env_section(const std::string& type, const std::function<void(SectionTypes&)>& add);

/// Registers `Settings` (a visit_fields struct) as the section env.<type>; the env's
/// register_<name>() calls it, in builds with and without the env's simulator.
template <class Settings>
void register_env_section(const std::string& type) {
  add_env_section(type, [&type](SectionTypes& types) { types.add<Settings>(type); });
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
