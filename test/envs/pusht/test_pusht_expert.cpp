#include <catch2/catch.hpp>

#include <optional>
#include <vector>

#include "envs/pusht/pusht_env.h"
#include "envs/pusht/pusht_expert.h"
#include "envs/pusht/pusht_modes.h"
#include "hcp/core/error.h"
#include "test/support/expert_episode.h"

namespace pt = hcp::envs::pusht;

namespace {

using Episode = hcp::test::ExpertEpisode;
using hcp::test::run_expert_episode;

pt::PushTSettings state_only() {
  pt::PushTSettings s;
  s.obs = "state";
  return s;
}

}  // namespace

TEST_CASE("the pusht expert solves fixed seeds in the requested mode", "[pusht]") {
  const pt::PushTSettings settings = state_only();
  pt::PushTEnv env(settings);
  pt::PushTExpert expert(settings);
  const pt::PushTModeLabeller labeller;
  for (int k = 0; k < 6; ++k) {
    const int mode = k % 2;
    const std::uint64_t seed = 1000 + k;
    INFO("seed " << seed << " mode " << mode);
    const Episode e = run_expert_episode(env, expert, seed, mode);
    CHECK(expert.mode() == mode);
    CHECK(e.last.success);
    CHECK(labeller.label(e.obs).mode == mode);
    for (const auto& a : e.actions) {
      REQUIRE(a.size() == 2);
      CHECK(a[0] >= 0.0f);
      CHECK(a[0] <= 512.0f);
      CHECK(a[1] >= 0.0f);
      CHECK(a[1] <= 512.0f);
    }
  }
}

TEST_CASE("the pusht expert is deterministic and draws the mode from the seed", "[pusht]") {
  const pt::PushTSettings settings = state_only();
  pt::PushTEnv env(settings);
  pt::PushTExpert expert(settings);
  const Episode a = run_expert_episode(env, expert, 7, 1);
  const Episode b = run_expert_episode(env, expert, 7, 1);
  CHECK(a.actions == b.actions);
  // The other mode goes round the other way from the same start.
  const Episode c = run_expert_episode(env, expert, 7, 0);
  CHECK(a.actions != c.actions);

  bool seen[2] = {false, false};
  for (std::uint64_t seed = 0; seed < 16; ++seed) {
    expert.reset(seed, std::nullopt);
    REQUIRE((expert.mode() == 0 || expert.mode() == 1));
    seen[expert.mode()] = true;
  }
  CHECK(seen[0]);
  CHECK(seen[1]);
}

TEST_CASE("the pusht expert rejects inconsistent depths", "[pusht]") {
  pt::PushTSettings settings = state_only();
  settings.expert.min_depth = 30;
  settings.expert.max_depth = 40;
  CHECK_THROWS_AS(pt::PushTExpert(settings), hcp::ConfigError);
}
