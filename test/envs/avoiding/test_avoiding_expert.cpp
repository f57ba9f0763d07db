#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <set>

#include "envs/avoiding/avoiding_env.h"
#include "envs/avoiding/avoiding_expert.h"
#include "envs/avoiding/avoiding_geometry.h"
#include "envs/avoiding/avoiding_modes.h"
#include "hcp/core/error.h"
#include "test/support/expert_episode.h"

namespace av = hcp::envs::avoiding;

namespace {

using Episode = hcp::test::ExpertEpisode;
using hcp::test::run_expert_episode;

}  // namespace

TEST_CASE("the expert succeeds in every mode and is labelled with it", "[avoiding]") {
  av::AvoidingEnv env;
  av::AvoidingExpert expert;
  const av::AvoidingModeLabeller labeller;
  std::set<int> pauses;
  std::set<double> speeds;
  for (int mode = 0; mode < 24; ++mode) {
    INFO("mode " << mode);
    const Episode e = run_expert_episode(env, expert, 100 + mode, mode);
    CHECK(expert.mode() == mode);
    CHECK(e.last.success);
    CHECK(e.last.info.at("collision") == 0.0);
    CHECK(labeller.label(e.obs).mode == mode);
    CHECK(expert.plan().min_clearance >= av::ExpertSettings{}.margin);
    pauses.insert(expert.plan().pause_steps);
    speeds.insert(expert.plan().speed);
    // Smooth: the command's velocity changes by little from one step to the next once moving.
    double worst = 0;
    for (size_t k = expert.plan().pause_steps + 1; k + 1 < e.actions.size(); ++k) {
      for (int d = 0; d < 2; ++d) worst = std::max(worst, double(std::fabs(e.actions[k + 1][d] - e.actions[k][d])));
    }
    // m per step per step; the per-axis action limit is 0.0125, and D3IL's gamepad demos jump by
    // 0.005 (env_017, steps 43 -> 44).
    CHECK(worst < 0.005);
    for (const auto& a : e.actions) {
      CHECK(std::fabs(a[0]) <= 0.0125f + 1e-7f);
      CHECK(std::fabs(a[1]) <= 0.0125f + 1e-7f);
    }
  }
  CHECK(pauses.size() >= 4);   // timing varies
  CHECK(speeds.size() == 24);  // speed varies
}

TEST_CASE("the expert is deterministic in its seed and varies between seeds", "[avoiding]") {
  av::AvoidingEnv env;
  av::AvoidingExpert expert;
  const Episode a = run_expert_episode(env, expert, 5, 7);
  const Episode b = run_expert_episode(env, expert, 5, 7);
  CHECK(a.actions == b.actions);
  const Episode c = run_expert_episode(env, expert, 6, 7);
  CHECK(a.actions != c.actions);
  // The passage through row 2 (mode 7: the middle gap) moves with the seed: lateral offset.
  auto x_at_row2 = [](const Episode& e) {
    for (const auto& o : e.obs) {
      if (o.at("state").data[1] >= 0.08f) return o.at("state").data[0];
    }
    return 0.0f;
  };
  CHECK(x_at_row2(a) != x_at_row2(c));
  // Without a requested mode the seed draws one.
  std::set<int> drawn;
  for (std::uint64_t s = 0; s < 40; ++s) {
    expert.reset(s, std::nullopt);
    drawn.insert(expert.mode());
  }
  CHECK(drawn.size() >= 15);
  CHECK_THROWS_AS(expert.reset(0, 24), hcp::Error);
  av::AvoidingSettings bad;
  bad.expert.speed_min = 0.02;
  CHECK_THROWS_AS(av::AvoidingExpert(bad), hcp::ConfigError);
}
