#include "hcp/eval/rollout_metrics.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "hcp/eval/bootstrap_interval.h"

namespace hcp::eval {

RolloutMetrics summarize_rollouts(const RolloutResult& result, int num_modes, int warmup_calls) {
  RolloutMetrics m;
  m.episodes = static_cast<int>(result.episodes.size());
  std::vector<int> modes;
  long long calls = 0;
  long long nfe = 0;
  double wall = 0.0;
  double steps = 0.0;
  for (const EpisodeRecord& e : result.episodes) {
    if (e.success) {
      ++m.successes;
      modes.push_back(e.mode.mode);
    }
    calls += e.policy_calls;
    nfe += e.nfe;
    wall += e.wall_s;
    steps += e.steps;
  }
  if (m.episodes > 0) {
    m.success_rate = static_cast<double>(m.successes) / m.episodes;
    m.episode_s_mean = wall / m.episodes;
    m.steps_mean = steps / m.episodes;
  }
  m.diversity = mode_diversity(modes, num_modes);
  m.scored = result.scored;
  if (m.scored) {
    std::vector<double> best;
    for (const EpisodeRecord& e : result.episodes) best.push_back(e.max_reward);
    if (const std::optional<MeanInterval> s = bootstrap_mean_interval(best)) {
      m.score = s->mean;
      m.score_low = s->low;
      m.score_high = s->high;
    }
  }
  m.nfe = calls > 0 ? static_cast<double>(nfe) / static_cast<double>(calls) : 0.0;

  const std::size_t total = result.call_latency_ms.size();
  const std::size_t skip = total > static_cast<std::size_t>(std::max(warmup_calls, 0))
                               ? static_cast<std::size_t>(warmup_calls)
                               : 0;
  const std::vector<double> timed(result.call_latency_ms.begin() + static_cast<long>(skip),
                                  result.call_latency_ms.end());
  m.timed_calls = static_cast<int>(timed.size());
  m.call_ms_median = quantile(timed, 0.5);
  m.call_ms_p90 = quantile(timed, 0.9);
  double batch = 0.0;
  for (const int b : result.call_batch) batch += b;
  m.mean_batch =
      result.call_batch.empty() ? 0.0 : batch / static_cast<double>(result.call_batch.size());
  return m;
}

}  // namespace hcp::eval
