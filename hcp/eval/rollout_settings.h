// How a policy is evaluated in an env: how many episodes, how many envs stepped side by side, and
// what is recorded. The `eval:` section of an experiment builds on this.
#pragma once

#include <cstdint>
#include <vector>

#include "hcp/core/settings_io.h"

namespace hcp::eval {

struct RolloutSettings {
  int episodes = 100;      ///< trials (the paper: 100 per simulation task)
  int num_envs = 10;       ///< envs stepped in parallel; one batched policy call serves them all
  int threads = 0;         ///< worker threads stepping the envs; 0 = min(num_envs, cores)
  int max_steps = 0;       ///< per-episode step limit; 0 = the env's own (Avoiding: 250)
  std::uint64_t seed = 0;  ///< episode i resets its env with derive_seed(seed, "episode.i")
  std::vector<int> video_episodes;  ///< episode indices whose frames are kept for an mp4
  /// Time per action sequence at batch 1 (the paper's latency): after the batched episodes, one
  /// more episode in a single env, cut after this many policy calls; 0 = skip it.
  int latency_calls = 20;
};

template <class V>
void visit_fields(V& v, RolloutSettings& s) {
  v.field("episodes", s.episodes, Rule().min(1));
  v.field("num_envs", s.num_envs, Rule().min(1));
  v.field("threads", s.threads, Rule().min(0));
  v.field("max_steps", s.max_steps, Rule().min(0));
  v.field("seed", s.seed);
  v.field("video_episodes", s.video_episodes);
  v.field("latency_calls", s.latency_calls, Rule().min(0));
}

}  // namespace hcp::eval
