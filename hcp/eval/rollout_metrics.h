// The metrics of one evaluation (docs/evaluation.md, the paper's Sec. V-A) from the records of a
// rollout run: success rate, diversity over the solution families of the successful rollouts, NFE
// and the wall time of the policy calls and of whole episodes.
#pragma once

#include "hcp/core/quantile.h"
#include "hcp/eval/diversity.h"
#include "hcp/eval/episode_record.h"

namespace hcp::eval {

struct RolloutMetrics {
  int episodes = 0;
  int successes = 0;
  double success_rate = 0.0;  ///< successes / episodes (the paper's Acc.)
  /// Where the env's reward is a score (RolloutResult::scored): the mean over episodes of each
  /// episode's maximum reward (DP's mean_score) and its 95% percentile-bootstrap interval.
  bool scored = false;
  double score = 0.0, score_low = 0.0, score_high = 0.0;
  ModeDiversity diversity;      ///< over successful episodes only
  double nfe = 0.0;             ///< network evaluations per action sequence (mean over calls)
  int timed_calls = 0;          ///< policy calls the latency figures are taken over
  double call_ms_median = 0.0;  ///< wall time of one batched policy call, after warm-up
  double call_ms_p90 = 0.0;
  double mean_batch = 0.0;      ///< envs served per call (a call generates that many sequences)
  double episode_s_mean = 0.0;  ///< wall time from reset to done, mean over episodes
  double steps_mean = 0.0;      ///< env steps per episode
};

/// `num_modes`: the task's number of solution families (from its ModeLabeller). The first
/// `warmup_calls` policy calls are left out of the latency figures (allocator and thread-pool
/// start-up); when there are no more calls than that, all are used.
RolloutMetrics summarize_rollouts(const RolloutResult& result, int num_modes, int warmup_calls = 2);

using hcp::quantile;  // (hcp/core/quantile.h) the latency figures' order statistics

}  // namespace hcp::eval
