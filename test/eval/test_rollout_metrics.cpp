// The metrics of an evaluation from its records (docs/evaluation.md, "Metrics").
#include <catch2/catch.hpp>

#include <cmath>

#include "hcp/eval/rollout_metrics.h"

TEST_CASE("rollout metrics: success, diversity over successes, NFE, latency quantiles",
          "[eval][metrics]") {
  CHECK(hcp::eval::quantile({}, 0.5) == 0.0);
  CHECK(hcp::eval::quantile({3, 1, 2}, 0.5) == 2.0);
  CHECK(hcp::eval::quantile({1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, 0.9) == Approx(9.1));
  CHECK(hcp::eval::quantile({4}, 0.9) == 4.0);

  hcp::eval::RolloutResult r;
  // Four episodes: three successes in modes 0, 0 and 2, one failure whose mode must not count.
  const int modes[] = {0, 0, 2, 1};
  const bool success[] = {true, true, true, false};
  for (int i = 0; i < 4; ++i) {
    hcp::eval::EpisodeRecord e;
    e.index = i;
    e.success = success[i];
    e.mode.mode = modes[i];
    e.policy_calls = 2;
    e.nfe = 2 * 26;
    e.steps = 10 + i;
    e.wall_s = 1.0 + i;
    r.episodes.push_back(e);
  }
  r.call_latency_ms = {100.0, 50.0, 10.0, 12.0, 11.0, 13.0};
  r.call_batch = {4, 4, 3, 3, 2, 2};

  const hcp::eval::RolloutMetrics m = hcp::eval::summarize_rollouts(r, 3, /*warmup_calls=*/2);
  CHECK(m.episodes == 4);
  CHECK(m.successes == 3);
  CHECK(m.success_rate == Approx(0.75));
  CHECK(m.diversity.distinct_modes == 2);
  CHECK(m.diversity.histogram == std::vector<int>{2, 0, 1});
  const double h = -(2.0 / 3 * std::log2(2.0 / 3) + 1.0 / 3 * std::log2(1.0 / 3));
  CHECK(m.diversity.entropy_bits == Approx(h));
  CHECK(m.nfe == Approx(26.0));
  CHECK(m.timed_calls == 4);                 // the two warm-up calls are left out
  CHECK(m.call_ms_median == Approx(11.5));
  CHECK(m.call_ms_p90 == Approx(12.7));
  CHECK(m.mean_batch == Approx(3.0));
  CHECK(m.episode_s_mean == Approx(2.5));
  CHECK(m.steps_mean == Approx(11.5));

  // With no more calls than the warm-up, every call is timed.
  r.call_latency_ms = {5.0};
  CHECK(hcp::eval::summarize_rollouts(r, 3, 2).timed_calls == 1);
}
