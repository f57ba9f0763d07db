// The registry of environments, keyed by the `env.type` string (STYLE.md §3).
//
// register_builtin_envs() fills it explicitly (static self-registration inside a static library
// is dropped by the linker); the make_* functions call it themselves, so it is idempotent and
// thread-safe. Avoiding is registered only in builds with MuJoCo (HCP_WITH_MUJOCO).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "envs/env_settings.h"
#include "hcp/env/env.h"

namespace hcp::envs {

/// How to build the three task-side objects of one env type.
struct EnvFactory {
  std::function<std::unique_ptr<env::Env>(const EnvSettings&)> make_env;
  std::function<std::unique_ptr<env::Expert>(const EnvSettings&)> make_expert;
  std::function<std::unique_ptr<env::ModeLabeller>(const EnvSettings&)> make_labeller;
};

/// Adds (or replaces) `type`.
void register_env(const std::string& type, EnvFactory factory);

/// Registers every env this build has. Safe to call any number of times.
void register_builtin_envs();

/// Throw hcp::ConfigError "env.type: unknown env 'x' (this build has: avoiding)" for a type
/// that is not registered.
std::unique_ptr<env::Env> make_env(const EnvSettings& settings);
std::unique_ptr<env::Expert> make_expert(const EnvSettings& settings);
std::unique_ptr<env::ModeLabeller> make_labeller(const EnvSettings& settings);

/// The registered types, sorted.
std::vector<std::string> env_types();

}  // namespace hcp::envs
