#include <catch2/catch.hpp>

#include <algorithm>
#include <string>
#include <vector>

#include "envs/avoiding/avoiding_settings.h"
#include "envs/env_registry.h"
#include "envs/pusht/pusht_settings.h"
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
  CHECK(s.section<hcp::envs::avoiding::AvoidingSettings>("avoiding").max_steps == 300);
  CHECK(s.section<hcp::envs::avoiding::AvoidingSettings>("avoiding").controller.damping_ratio == 0.5);
  CHECK(s.section<hcp::envs::avoiding::AvoidingSettings>("avoiding").substeps == 35);
  const hcp::envs::EnvSettings back = hcp::envs::parse_env_settings(
      "{\"env\": " + hcp::envs::env_settings_json(s) + "}", "json");
  CHECK(back.section<hcp::envs::avoiding::AvoidingSettings>("avoiding").max_steps == 300);
  CHECK(back.section<hcp::envs::avoiding::AvoidingSettings>("avoiding").controller.damping_ratio == 0.5);
  CHECK(back.section<hcp::envs::avoiding::AvoidingSettings>("avoiding").expert.margin == s.section<hcp::envs::avoiding::AvoidingSettings>("avoiding").expert.margin);
  CHECK(back.type == "avoiding");
  CHECK_THROWS_AS(hcp::envs::parse_env_settings("env:\n  avoiding:\n    max_step: 3\n", "t.yaml"),
                  hcp::ConfigError);
  CHECK_THROWS_AS(hcp::envs::parse_env_settings("", "t", {"env.avoiding.substeps=0"}),
                  hcp::ConfigError);
  const hcp::envs::EnvSettings p = hcp::envs::parse_env_settings(
      "env:\n  type: pusht\n  pusht:\n    obs: keypoints\n", "t.yaml", {"env.pusht.max_steps=200"});
  CHECK(p.section<hcp::envs::pusht::PushTSettings>("pusht").obs == "keypoints");
  CHECK(p.section<hcp::envs::pusht::PushTSettings>("pusht").max_steps == 200);
  CHECK(p.section<hcp::envs::pusht::PushTSettings>("pusht").k_p == 100.0);
  CHECK(hcp::envs::parse_env_settings("{\"env\": " + hcp::envs::env_settings_json(p) + "}", "json")
            .section<hcp::envs::pusht::PushTSettings>("pusht")
            .obs == "keypoints");
  CHECK_THROWS_AS(hcp::envs::parse_env_settings("", "t", {"env.pusht.obs=depth"}), hcp::ConfigError);
}

namespace {

struct ToySectionSettings {
  std::int64_t size = 4;
};

template <class V>
void visit_fields(V& v, ToySectionSettings& s) {
  v.field("size", s.size, hcp::Rule().min(1));
}

}  // namespace

TEST_CASE("an env's settings section is its own folder's struct, registered with the env", "[envs]") {
  hcp::envs::register_env_section<ToySectionSettings>("test_toy");
  const hcp::envs::EnvSettings s = hcp::envs::parse_env_settings(
      "env:\n  type: avoiding\n  test_toy:\n    size: 9\n", "toy.yaml");
  CHECK(s.section<ToySectionSettings>("test_toy").size == 9);
  CHECK(hcp::envs::env_settings_json(s).find("\"test_toy\":{\"size\":9}") != std::string::npos);
  CHECK_THROWS_WITH(hcp::envs::parse_env_settings("env:\n  test_toy:\n    size: 0\n", "toy.yaml"),
                    Catch::Contains("env.test_toy.size"));
  CHECK_THROWS_WITH(hcp::envs::parse_env_settings("env:\n  test_toyy: {}\n", "toy.yaml"),
                    Catch::Contains("env.test_toyy"));
  // A type's key beside `type` (the flat form samplers once used) names where it goes.
  CHECK_THROWS_WITH(
      hcp::envs::parse_env_settings("env:\n  type: avoiding\n  size: 3\n", "toy.yaml"),
      Catch::Contains("toy.yaml:3") &&
          Catch::Contains("env.size: a key of type test_toy's own section: write it as "
                          "env.test_toy.size"));
  // The built-in sections are there whatever the build has (configs list them side by side).
  CHECK(hcp::envs::env_settings_json(hcp::envs::EnvSettings{}).find("\"pusht\":{") != std::string::npos);
}

TEST_CASE("the env part of a stage key is the chosen type's section alone", "[envs]") {
  hcp::envs::EnvSettings avoiding;
  avoiding.type = "avoiding";
  const std::string key = hcp::envs::env_key_yaml(avoiding);
  // Exactly `type` and env.avoiding: no other registered type's section, so registering one
  // more type cannot change it.
  hcp::SettingsWriter only;
  std::string type = "avoiding";
  only.field("type", type);
  only.section("avoiding", avoiding.section<hcp::envs::avoiding::AvoidingSettings>("avoiding"));
  CHECK(key == hcp::yaml_text(only.node()));
  CHECK(key.find("pusht") == std::string::npos);
  // Another env's settings leave it; the chosen env's change it.
  hcp::envs::EnvSettings changed_pusht = avoiding;
  changed_pusht.section<hcp::envs::pusht::PushTSettings>("pusht").max_steps = 77;
  CHECK(hcp::envs::env_key_yaml(changed_pusht) == key);
  hcp::envs::EnvSettings changed_avoiding = avoiding;
  changed_avoiding.section<hcp::envs::avoiding::AvoidingSettings>("avoiding").max_steps = 123;
  CHECK(hcp::envs::env_key_yaml(changed_avoiding) != key);
  hcp::envs::EnvSettings pusht = avoiding;
  pusht.type = "pusht";
  CHECK_THAT(hcp::envs::env_key_yaml(pusht), Catch::Contains("pusht:"));
  CHECK(hcp::envs::env_key_yaml(pusht).find("avoiding:") == std::string::npos);
}
