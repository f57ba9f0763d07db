// The `env:` section of an experiment: which environment, and the settings of each kind.
#pragma once

#include <string>
#include <vector>

#include "envs/avoiding/avoiding_settings.h"
#include "envs/pusht/pusht_settings.h"
#include "hcp/core/settings_io.h"

namespace hcp::envs {

struct EnvSettings {
  std::string type = "avoiding";        ///< registered env type (envs/env_registry.h)
  avoiding::AvoidingSettings avoiding;  ///< used when type is "avoiding"
  pusht::PushTSettings pusht;           ///< used when type is "pusht"
};

template <class V>
void visit_fields(V& v, EnvSettings& s) {
  v.field("type", s.type);  // checked against the registry, which knows what this build has
  v.section("avoiding", s.avoiding);
  v.section("pusht", s.pusht);
}

/// Parses the `env:` section of `yaml_text` (a mapping; other top-level keys are ignored) with
/// `overrides` ("env.avoiding.max_steps=300") applied. An empty text gives the defaults.
/// Throws ConfigError naming `source`, the line and the key.
EnvSettings parse_env_settings(const std::string& yaml_text, const std::string& source,
                               const std::vector<std::string>& overrides = {});

/// The settings as a JSON object text ({"type": ..., "avoiding": {...}}), every field present;
/// parse_env_settings("{\"env\": " + json + "}") reads it back.
std::string env_settings_json(const EnvSettings& settings);

}  // namespace hcp::envs
