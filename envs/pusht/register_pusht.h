// Push-T-Sim's entry in the env registry (envs/env_registry.h), under `env.type: pusht`.
// Compiled in every build; the env's own files only with Box2D (HCP_WITH_BOX2D).
#pragma once

namespace hcp::envs::pusht {

/// Registers "pusht": the env, its scripted expert and mode labeller in builds with Box2D, else
/// an unavailable entry saying that it needs Box2D. register_builtin_envs() calls it.
void register_pusht();

}  // namespace hcp::envs::pusht
