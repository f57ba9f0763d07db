#include <catch2/catch.hpp>

#include <algorithm>
#include <string>
#include <vector>

#include "envs/env_registry.h"
#include "hcp/core/error.h"

// What each env does through the registry is test_registered_envs.cpp; this is the registry.
TEST_CASE("an unknown env type names what this build has", "[envs]") {
  hcp::envs::EnvSettings settings;
  settings.type = "cartpole";
  try {
    hcp::envs::make_env(settings);
    FAIL("no error for an unknown type");
  } catch (const hcp::ConfigError& e) {
    const std::string message = e.what();
    CHECK_THAT(message, Catch::StartsWith("env.type: unknown env 'cartpole' (this build has: "));
    for (const std::string& type : hcp::envs::env_types()) {
      CHECK_THAT(message, Catch::Contains(type));
    }
  }
  CHECK_THROWS_AS(hcp::envs::make_expert(settings), hcp::ConfigError);
  CHECK_THROWS_AS(hcp::envs::make_labeller(settings), hcp::ConfigError);
}

TEST_CASE("an env registered as unavailable is listed with what it needs, not built", "[envs]") {
  hcp::envs::register_unavailable_env("test_unavailable", "a test entry", "Nothing (HCP_TEST=ON)");
  const std::vector<std::string> types = hcp::envs::env_types();
  CHECK(std::find(types.begin(), types.end(), "test_unavailable") == types.end());
  bool listed = false;
  for (const hcp::envs::EnvEntry& entry : hcp::envs::env_entries()) {
    if (entry.type != "test_unavailable") continue;
    listed = true;
    CHECK(entry.description == "a test entry");
    CHECK(entry.needs == "Nothing (HCP_TEST=ON)");
  }
  CHECK(listed);
  hcp::envs::EnvSettings settings;
  settings.type = "test_unavailable";
  CHECK_THROWS_WITH(hcp::envs::make_env(settings),
                    Catch::EndsWith("; test_unavailable needs Nothing (HCP_TEST=ON)"));
  const std::string help = hcp::envs::env_types_help();
  CHECK_THAT(help, Catch::Contains("; test_unavailable needs Nothing (HCP_TEST=ON)"));
  for (const std::string& type : types) CHECK_THAT(help, Catch::Contains(type + " ("));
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
