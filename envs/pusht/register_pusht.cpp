#include "envs/pusht/register_pusht.h"

#include <memory>
#include <utility>

#include "envs/env_registry.h"
#include "envs/pusht/pusht_settings.h"
#ifdef HCP_WITH_BOX2D
#include "envs/pusht/pusht_env.h"
#include "envs/pusht/pusht_expert.h"
#include "envs/pusht/pusht_modes.h"
#endif

namespace hcp::envs::pusht {

void register_pusht() {
  register_env_section<PushTSettings>("pusht");  // env.pusht, in every build
  const char* description = "Diffusion Policy's Push-T in Box2D, 2 modes";
#ifdef HCP_WITH_BOX2D
  EnvFactory factory;
  factory.make_env = [](const EnvSettings& s) -> std::unique_ptr<task::Env> {
    return std::make_unique<PushTEnv>(s.section<PushTSettings>("pusht"));
  };
  factory.make_expert = [](const EnvSettings& s) -> std::unique_ptr<task::Expert> {
    return std::make_unique<PushTExpert>(s.section<PushTSettings>("pusht"));
  };
  factory.make_labeller = [](const EnvSettings&) -> std::unique_ptr<task::ModeLabeller> {
    return std::make_unique<PushTModeLabeller>();
  };
  register_env("pusht", std::move(factory), description);
#else
  register_unavailable_env("pusht", description, "Box2D (HCP_WITH_BOX2D=ON)");
#endif
}

}  // namespace hcp::envs::pusht
