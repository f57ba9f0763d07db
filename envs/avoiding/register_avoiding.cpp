#include "envs/avoiding/register_avoiding.h"

#include <memory>
#include <utility>

#include "envs/env_registry.h"
#include "envs/avoiding/avoiding_settings.h"
#ifdef HCP_WITH_MUJOCO
#include "envs/avoiding/avoiding_env.h"
#include "envs/avoiding/avoiding_expert.h"
#include "envs/avoiding/avoiding_modes.h"
#endif

namespace hcp::envs::avoiding {

void register_avoiding() {
  register_env_section<AvoidingSettings>("avoiding");  // env.avoiding, in every build
  const char* description = "D3IL's obstacle avoidance in MuJoCo, 24 modes";
#ifdef HCP_WITH_MUJOCO
  EnvFactory factory;
  factory.make_env = [](const EnvSettings& s) -> std::unique_ptr<task::Env> {
    return std::make_unique<AvoidingEnv>(s.section<AvoidingSettings>("avoiding"));
  };
  factory.make_expert = [](const EnvSettings& s) -> std::unique_ptr<task::Expert> {
    return std::make_unique<AvoidingExpert>(s.section<AvoidingSettings>("avoiding"));
  };
  factory.make_labeller = [](const EnvSettings&) -> std::unique_ptr<task::ModeLabeller> {
    return std::make_unique<AvoidingModeLabeller>();
  };
  register_env("avoiding", std::move(factory), description);
#else
  register_unavailable_env("avoiding", description, "MuJoCo (HCP_WITH_MUJOCO=ON)");
#endif
}

}  // namespace hcp::envs::avoiding
