// The metrics of an evaluation from its records (docs/evaluation.md, "Metrics").
#include <catch2/catch.hpp>
#include <cmath>

#include "hcp/eval/bootstrap_interval.h"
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
  CHECK(m.timed_calls == 4);  // the two warm-up calls are left out
  CHECK(m.call_ms_median == Approx(11.5));
  CHECK(m.call_ms_p90 == Approx(12.7));
  CHECK(m.mean_batch == Approx(3.0));
  CHECK(m.episode_s_mean == Approx(2.5));
  CHECK(m.steps_mean == Approx(11.5));

  // With no more calls than the warm-up, every call is timed.
  r.call_latency_ms = {5.0};
  CHECK(hcp::eval::summarize_rollouts(r, 3, 2).timed_calls == 1);
}

TEST_CASE("rollout metrics: the Score is the mean of each episode's maximum reward",
          "[eval][metrics]") {
  hcp::eval::RolloutResult r;
  const double best[] = {1.0, 0.5, 0.25, 0.25};
  for (int i = 0; i < 4; ++i) {
    hcp::eval::EpisodeRecord e;
    e.index = i;
    e.success = best[i] >= 1.0;
    e.max_reward = best[i];
    r.episodes.push_back(e);
  }
  CHECK_FALSE(hcp::eval::summarize_rollouts(r, 2).scored);  // envs whose reward is no score
  r.scored = true;
  const hcp::eval::RolloutMetrics m = hcp::eval::summarize_rollouts(r, 2);
  CHECK(m.scored);
  CHECK(m.score == Approx(0.5));
  CHECK(m.score_low >= 0.25);
  CHECK(m.score_low < 0.5);
  CHECK(m.score_high > 0.5);
  CHECK(m.score_high <= 1.0);
}

TEST_CASE("bootstrap interval: covers the mean, shrinks with n, is the same every run",
          "[eval][metrics]") {
  CHECK_FALSE(hcp::eval::bootstrap_mean_interval({}).has_value());
  const auto one = hcp::eval::bootstrap_mean_interval({0.3});
  REQUIRE(one);
  CHECK(one->low == Approx(0.3));
  CHECK(one->high == Approx(0.3));
  std::vector<double> small, large;
  for (int i = 0; i < 20; ++i) small.push_back(i % 2);
  for (int i = 0; i < 2000; ++i) large.push_back(i % 2);
  const auto a = hcp::eval::bootstrap_mean_interval(small);
  const auto b = hcp::eval::bootstrap_mean_interval(large);
  REQUIRE(a);
  REQUIRE(b);
  CHECK(a->mean == Approx(0.5));
  CHECK(a->low < 0.5);
  CHECK(a->high > 0.5);
  // The normal approximation: half-width 1.96 sqrt(0.25 / n): 0.22 for 20, 0.022 for 2000.
  CHECK(a->high - a->low == Approx(2 * 0.219).margin(0.06));
  CHECK(b->high - b->low == Approx(2 * 0.0219).margin(0.006));
  const auto again = hcp::eval::bootstrap_mean_interval(small);
  CHECK(again->low == a->low);
  CHECK(again->high == a->high);
}
