#include <catch2/catch.hpp>

#include "envs/env_registry.h"
#include "hcp/core/error.h"

TEST_CASE("the registry builds avoiding and names the valid types", "[envs]") {
  const std::vector<std::string> types = hcp::envs::env_types();
  hcp::envs::EnvSettings settings;
#ifdef HCP_WITH_MUJOCO
  CHECK(std::find(types.begin(), types.end(), "avoiding") != types.end());
  auto env = hcp::envs::make_env(settings);
  CHECK(env->name() == "avoiding");
  CHECK(hcp::envs::make_labeller(settings)->num_modes() == 24);
  auto expert = hcp::envs::make_expert(settings);
  expert->reset(0, 3);
  CHECK(expert->mode() == 3);
#endif
#ifdef HCP_WITH_BOX2D
  CHECK(std::find(types.begin(), types.end(), "pusht") != types.end());
  hcp::envs::EnvSettings pusht;
  pusht.type = "pusht";
  pusht.pusht.obs = "state";
  CHECK(hcp::envs::make_env(pusht)->name() == "pusht");
  CHECK(hcp::envs::make_labeller(pusht)->num_modes() == 2);
  auto pusher = hcp::envs::make_expert(pusht);
  pusher->reset(0, 1);
  CHECK(pusher->mode() == 1);
#endif
  settings.type = "cartpole";
  try {
    hcp::envs::make_env(settings);
    FAIL("no error for an unknown type");
  } catch (const hcp::ConfigError& e) {
    CHECK(std::string(e.what()).find("cartpole") != std::string::npos);
    CHECK(std::string(e.what()).find("avoiding") != std::string::npos);
  }
}

TEST_CASE("env settings parse with overrides and round-trip through JSON", "[envs]") {
  const hcp::envs::EnvSettings s = hcp::envs::parse_env_settings(
      "env:\n  type: avoiding\n  avoiding:\n    max_steps: 300\n", "test.yaml",
      {"env.avoiding.controller.damping_ratio=0.5"});
  CHECK(s.avoiding.max_steps == 300);
  CHECK(s.avoiding.controller.damping_ratio == 0.5);
  CHECK(s.avoiding.substeps == 35);
  const hcp::envs::EnvSettings back = hcp::envs::parse_env_settings(
      "{\"env\": " + hcp::envs::env_settings_json(s) + "}", "json");
  CHECK(back.avoiding.max_steps == 300);
  CHECK(back.avoiding.controller.damping_ratio == 0.5);
  CHECK(back.avoiding.expert.margin == s.avoiding.expert.margin);
  CHECK(back.type == "avoiding");
  CHECK_THROWS_AS(hcp::envs::parse_env_settings("env:\n  avoiding:\n    max_step: 3\n", "t.yaml"),
                  hcp::ConfigError);
  CHECK_THROWS_AS(hcp::envs::parse_env_settings("", "t", {"env.avoiding.substeps=0"}),
                  hcp::ConfigError);
  const hcp::envs::EnvSettings p = hcp::envs::parse_env_settings(
      "env:\n  type: pusht\n  pusht:\n    obs: keypoints\n", "t.yaml", {"env.pusht.max_steps=200"});
  CHECK(p.pusht.obs == "keypoints");
  CHECK(p.pusht.max_steps == 200);
  CHECK(p.pusht.k_p == 100.0);
  CHECK(hcp::envs::parse_env_settings("{\"env\": " + hcp::envs::env_settings_json(p) + "}", "json")
            .pusht.obs == "keypoints");
  CHECK_THROWS_AS(hcp::envs::parse_env_settings("", "t", {"env.pusht.obs=depth"}), hcp::ConfigError);
}
