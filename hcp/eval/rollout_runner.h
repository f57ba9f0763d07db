// The vectorized rollout runner shared by every env (docs/evaluation.md; the eval/ layer of
// docs/architecture.md): B envs stepped side by side by worker threads, one batched Policy call
// per decision on the To-step observation history, execution of the first Ta actions of each
// chunk, and one record per episode.
//
// Scheduling: B slots; a slot whose episode ends starts the next pending episode at once, so
// the batch stays full until the last episodes. Episode i always resets its env with
// derive_seed(settings.seed, "episode.i"), whatever B is; the policy's noise comes from one CPU
// generator seeded with derive_seed(settings.seed, "policy.noise"), drawn for the whole batch,
// so the same seed and the same num_envs give identical results.
#pragma once

#include <functional>
#include <memory>

#include "hcp/task/env.h"
#include "hcp/eval/episode_record.h"
#include "hcp/eval/rollout_settings.h"

namespace hcp::policy {
class Policy;
}

namespace hcp::eval {

/// The task side of an evaluation: how to make one env, and how to name an episode's mode.
struct RolloutTask {
  std::function<std::unique_ptr<task::Env>()> make_env;
  const task::ModeLabeller* labeller = nullptr;  ///< optional; must be safe to call concurrently
  /// Called after every finished episode with (finished, total); optional.
  std::function<void(int, int)> on_episode;
};

/// How the method side consumes and produces time: To observations in, Ta actions executed
/// (the Policy returns [B, Ta, Da]; at most Ta of them are executed).
struct PolicyChunking {
  int n_obs_steps = 2;     ///< To
  int n_action_steps = 8;  ///< Ta
};

/// Runs settings.episodes episodes. Observations passed to the policy: every key of the env,
/// [B, To, shape...] float (the Policy contract). Records keep the observations of rank-1
/// (low-dim) keys only, so image envs do not keep every frame twice.
RolloutResult run_rollouts(const RolloutTask& task, policy::Policy& policy,
                           const PolicyChunking& chunking, const RolloutSettings& settings);

}  // namespace hcp::eval
