// The registry of environments, keyed by the `env.type` string (registries:
// docs/architecture.md).
//
// register_builtin_envs() fills it explicitly (static self-registration inside a static library
// is dropped by the linker) with one call per env folder, envs/<name>/register_<name>.cpp. An env
// this build lacks (Avoiding without MuJoCo, Push-T without Box2D) is registered as unavailable,
// naming what it needs, so that the unknown-env error and the help texts can say so. The other
// functions call register_builtin_envs() themselves; it is idempotent and thread-safe.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "envs/env_settings.h"
#include "hcp/task/env.h"

namespace hcp::envs {

/// How to build the three task-side objects of one env type. Only make_env is required: an env
/// without an expert runs on recorded datasets (dataset.path), and one without a labeller has
/// one mode (task::OneModeLabeller).
struct EnvFactory {
  std::function<std::unique_ptr<task::Env>(const EnvSettings&)> make_env;
  std::function<std::unique_ptr<task::Expert>(const EnvSettings&)> make_expert;  ///< optional
  std::function<std::unique_ptr<task::ModeLabeller>(const EnvSettings&)>
      make_labeller;  ///< optional
};

/// What the registry knows of one env type.
struct EnvEntry {
  std::string type;         ///< the `env.type` string, e.g. "avoiding"
  std::string description;  ///< one line for help texts, e.g. "D3IL's obstacle avoidance"
  std::string needs;        ///< what this build lacks for it ("MuJoCo (HCP_WITH_MUJOCO=ON)"), or ""
  bool has_expert = false;  ///< it registers an Expert (collection works)
  bool has_labeller = false;  ///< it registers a ModeLabeller (else one mode)
};

/// Adds (or replaces) `type`, which this build can make; `description` is its line in help texts.
void register_env(const std::string& type, EnvFactory factory,
                  const std::string& description = "");

/// Adds (or replaces) `type` as one this build lacks: make_* throw ConfigError saying that it
/// needs `needs` (e.g. "MuJoCo (HCP_WITH_MUJOCO=ON)"); env_types() leaves it out.
void register_unavailable_env(const std::string& type, const std::string& description,
                              const std::string& needs);

/// Registers every env this build has, and the others as unavailable. Safe to call any number of
/// times.
void register_builtin_envs();

/// Throw hcp::ConfigError "env.type: unknown env 'x' (this build has: avoiding)" for a type
/// that is not registered, with "; x needs ..." for one this build lacks.
std::unique_ptr<task::Env> make_env(const EnvSettings& settings);
/// make_expert: ConfigError when the type registers no expert. make_labeller: a
/// task::OneModeLabeller when it registers no labeller.
std::unique_ptr<task::Expert> make_expert(const EnvSettings& settings);
std::unique_ptr<task::ModeLabeller> make_labeller(const EnvSettings& settings);

/// The types this build can make, sorted.
std::vector<std::string> env_types();

/// Every registered type, those this build lacks included, sorted by type.
std::vector<EnvEntry> env_entries();

/// The env types for a help text: "avoiding (D3IL's obstacle avoidance) or pusht (...)", then
/// "; x needs ..." for each type this build lacks.
std::string env_types_help();

}  // namespace hcp::envs
