// The switch-time result over several seeds (switch.seeds): switch_time.json with every seed's
// N_s, its round trip, a switch_time.json written before switch.seeds, and the one-line summaries.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

#include "hcp/core/error.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/experiment/switch_time.h"

namespace {

// Three seeds selecting N_s = 47, 50 and (no step met the rule) the fallback 25: the median is
// 47, seed 0's.
hcp::experiment::SwitchTimeOutcome three_seeds() {
  hcp::experiment::SwitchTimeOutcome o;
  o.found = true;
  o.t_switch = 33;
  o.prefix_steps = 47;
  o.reason = "t = 33: gap 0.7 >= 0.5";
  o.chain_steps = 80;
  o.observations = 8;
  o.samples = 256;
  o.per_seed = {{0, true, 33, 47}, {0xFFFFFFFFFFFFFFF0ULL, true, 30, 50}, {12345, false, 55, 25}};
  o.median_seed = 0;
  o.seconds = 1.5;
  return o;
}

}  // namespace

TEST_CASE("switch.seeds: 3 by default, at least 1", "[experiment][switch]") {
  CHECK(
      hcp::experiment::load_experiment_text("name: e\n", "e.yaml", {}).settings.switch_time.seeds ==
      3);
  CHECK(hcp::experiment::load_experiment_text("name: e\nswitch: {seeds: 1}\n", "e.yaml", {})
            .settings.switch_time.seeds == 1);
  CHECK_THROWS_WITH(
      hcp::experiment::load_experiment_text("name: e\nswitch: {seeds: 0}\n", "e.yaml", {}),
      Catch::Contains("switch.seeds"));
}

TEST_CASE("switch_time.json holds every seed's N_s and reads back", "[experiment][switch]") {
  const hcp::experiment::SwitchTimeOutcome o = three_seeds();
  const nlohmann::json j = hcp::experiment::switch_time_to_json(o);
  CHECK(j.at("prefix_steps") == 47);  // the pipeline's N_s: the median
  CHECK(j.at("t_switch") == 33);
  CHECK(j.at("median_seed") == 0);
  CHECK(j.at("prefix_min") == 25);
  CHECK(j.at("prefix_max") == 50);
  REQUIRE(j.at("per_seed").size() == 3);
  CHECK(j.at("per_seed")[1].at("seed").get<std::uint64_t>() == 0xFFFFFFFFFFFFFFF0ULL);
  CHECK(j.at("per_seed")[1].at("prefix_steps") == 50);
  CHECK(j.at("per_seed")[2].at("found") == false);

  const hcp::experiment::SwitchTimeOutcome back =
      hcp::experiment::switch_time_from_json(nlohmann::json::parse(j.dump()));
  CHECK(back.found);
  CHECK(back.t_switch == 33);
  CHECK(back.prefix_steps == 47);
  CHECK(back.reason == o.reason);
  CHECK(back.chain_steps == 80);
  CHECK(back.observations == 8);
  CHECK(back.samples == 256);
  CHECK(back.seconds == 1.5);
  CHECK(back.median_seed == 0);
  REQUIRE(back.per_seed.size() == 3);
  for (size_t i = 0; i < 3; ++i) {
    CHECK(back.per_seed[i].seed == o.per_seed[i].seed);
    CHECK(back.per_seed[i].found == o.per_seed[i].found);
    CHECK(back.per_seed[i].t_switch == o.per_seed[i].t_switch);
    CHECK(back.per_seed[i].prefix_steps == o.per_seed[i].prefix_steps);
  }

  nlohmann::json bad = j;
  bad["median_seed"] = 3;
  CHECK_THROWS_AS(hcp::experiment::switch_time_from_json(bad), hcp::Error);
}

TEST_CASE("a switch_time.json from before switch.seeds reads as one seed", "[experiment][switch]") {
  const nlohmann::json old = nlohmann::json::parse(R"({
    "found": true, "t_switch": 32, "prefix_steps": 47, "reason": "t = 32: gap 0.706939 >= 0.5",
    "chain_steps": 80, "observations": 8, "samples": 256, "seconds": 42.0,
    "settings": {"samples": 256, "seed": 5, "tau": 0.5}})");
  const hcp::experiment::SwitchTimeOutcome o = hcp::experiment::switch_time_from_json(old);
  CHECK(o.prefix_steps == 47);
  CHECK(o.t_switch == 32);
  REQUIRE(o.per_seed.size() == 1);
  CHECK(o.per_seed[0].seed == 5);
  CHECK(o.per_seed[0].found);
  CHECK(o.per_seed[0].t_switch == 32);
  CHECK(o.per_seed[0].prefix_steps == 47);
  CHECK(o.median_seed == 0);
  CHECK(hcp::experiment::format_switch_range(o) == "N_s = 47");
  CHECK(hcp::experiment::format_switch_time(o) ==
        "t_s* = 32: prefix N_s = 47 of 80 steps (t = 32: gap 0.706939 >= 0.5); "
        "8 observations x 256 chains");

  // A stage summary (no settings): seed 0.
  nlohmann::json summary = old;
  summary.erase("settings");
  CHECK(hcp::experiment::switch_time_from_json(summary).per_seed.at(0).seed == 0);
}

TEST_CASE("the one-line summaries give the median, the range and every seed's N_s",
          "[experiment][switch]") {
  const hcp::experiment::SwitchTimeOutcome o = three_seeds();
  CHECK(hcp::experiment::format_switch_range(o) == "N_s = 47, range 25..50 over 3 seeds");
  CHECK(hcp::experiment::format_switch_time(o) ==
        "t_s* = 33: prefix N_s = 47 of 80 steps (t = 33: gap 0.7 >= 0.5); median over 3 seeds, "
        "N_s 25..50: 47, 50, 25 (fallback); 8 observations x 256 chains");
}
