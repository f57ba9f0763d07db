// Avoiding-Sim's entry in the env registry (envs/env_registry.h), under `env.type: avoiding`.
// Compiled in every build; the env's own files only with MuJoCo (HCP_WITH_MUJOCO).
#pragma once

namespace hcp::envs::avoiding {

/// Registers "avoiding": the env, its scripted expert and mode labeller in builds with MuJoCo,
/// else an unavailable entry saying that it needs MuJoCo. register_builtin_envs() calls it.
void register_avoiding();

}  // namespace hcp::envs::avoiding
