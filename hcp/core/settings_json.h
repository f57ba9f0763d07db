// Typed settings as JSON, for records (dataset env_args, stage summaries): the YAML tree that
// settings_to_yaml() writes, with each scalar as the JSON value it reads as.
#pragma once

#include <yaml-cpp/yaml.h>

#include <nlohmann/json.hpp>

#include "hcp/core/settings_io.h"

namespace hcp {

/// Maps to objects, sequences to arrays, scalars to integer, number, boolean or string (in that
/// order of preference), anything else to null.
nlohmann::json yaml_to_json(const YAML::Node& node);

/// Every field of `settings` (settings_io.h), as JSON.
template <class S>
nlohmann::json settings_to_json(const S& settings) {
  return yaml_to_json(settings_to_yaml(settings));
}

}  // namespace hcp
