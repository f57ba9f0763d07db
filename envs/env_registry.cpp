#include "envs/env_registry.h"

#include <map>
#include <mutex>

#include "hcp/core/error.h"
#include "hcp/core/text.h"

#ifdef HCP_WITH_MUJOCO
#include "envs/avoiding/avoiding_env.h"
#include "envs/avoiding/avoiding_expert.h"
#include "envs/avoiding/avoiding_modes.h"
#endif
#ifdef HCP_WITH_BOX2D
#include "envs/pusht/pusht_env.h"
#include "envs/pusht/pusht_expert.h"
#include "envs/pusht/pusht_modes.h"
#endif

namespace hcp::envs {
namespace {

struct Registry {
  std::mutex mutex;
  std::map<std::string, EnvFactory> factories;
};

Registry& registry() {
  static Registry instance;
  return instance;
}

EnvFactory find(const std::string& type) {
  register_builtin_envs();
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  const auto it = r.factories.find(type);
  if (it != r.factories.end()) return it->second;
  std::vector<std::string> known;
  for (const auto& [name, factory] : r.factories) known.push_back(name);
  std::string message = "env.type: unknown env '" + type + "' (this build has: " +
                        (known.empty() ? std::string("none") : join(known, ", ")) + ")";
#ifndef HCP_WITH_MUJOCO
  if (type == "avoiding") message += "; avoiding needs MuJoCo (HCP_WITH_MUJOCO=ON)";
#endif
#ifndef HCP_WITH_BOX2D
  if (type == "pusht") message += "; pusht needs Box2D (HCP_WITH_BOX2D=ON)";
#endif
  throw ConfigError(message);
}

}  // namespace

void register_env(const std::string& type, EnvFactory factory) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.factories[type] = std::move(factory);
}

void register_builtin_envs() {
  static std::once_flag once;
  std::call_once(once, [] {
#ifdef HCP_WITH_MUJOCO
    register_env("avoiding",
                 {[](const EnvSettings& s) -> std::unique_ptr<env::Env> {
                    return std::make_unique<avoiding::AvoidingEnv>(s.avoiding);
                  },
                  [](const EnvSettings& s) -> std::unique_ptr<env::Expert> {
                    return std::make_unique<avoiding::AvoidingExpert>(s.avoiding);
                  },
                  [](const EnvSettings&) -> std::unique_ptr<env::ModeLabeller> {
                    return std::make_unique<avoiding::AvoidingModeLabeller>();
                  }});
#endif
#ifdef HCP_WITH_BOX2D
    register_env("pusht",
                 {[](const EnvSettings& s) -> std::unique_ptr<env::Env> {
                    return std::make_unique<pusht::PushTEnv>(s.pusht);
                  },
                  [](const EnvSettings& s) -> std::unique_ptr<env::Expert> {
                    return std::make_unique<pusht::PushTExpert>(s.pusht);
                  },
                  [](const EnvSettings&) -> std::unique_ptr<env::ModeLabeller> {
                    return std::make_unique<pusht::PushTModeLabeller>();
                  }});
#endif
  });
}

std::unique_ptr<env::Env> make_env(const EnvSettings& settings) {
  return find(settings.type).make_env(settings);
}

std::unique_ptr<env::Expert> make_expert(const EnvSettings& settings) {
  return find(settings.type).make_expert(settings);
}

std::unique_ptr<env::ModeLabeller> make_labeller(const EnvSettings& settings) {
  return find(settings.type).make_labeller(settings);
}

std::vector<std::string> env_types() {
  register_builtin_envs();
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<std::string> types;
  for (const auto& [name, factory] : r.factories) types.push_back(name);
  return types;
}

}  // namespace hcp::envs
