// The pipeline sections of an experiment (methods, tasks, sweep, collect) and the stage cache's
// records and names.
#include <catch2/catch.hpp>

#include "hcp/core/atomic_file.h"
#include "hcp/core/digest.h"
#include "hcp/core/error.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/experiment/stage_cache.h"
#include "test/support/temp_dir.h"

using hcp::test::TempDir;

namespace {

hcp::experiment::ExperimentSettings parse_experiment(
    const std::string& yaml, const std::vector<std::string>& overrides = {}) {
  return hcp::experiment::load_experiment_text(yaml, "e.yaml", overrides).settings;
}

}  // namespace

TEST_CASE("pipeline settings: a method's set flattens nested mappings into key paths", "[experiment]") {
  const auto s = parse_experiment(
      "name: e\n"
      "methods:\n"
      "  - {name: DP-ddpm, set: {sampler.type: ddpm}}\n"
      "  - name: HCP\n"
      "    set: {sampler: {type: hcp, prefix_steps: 25}, eval: {video_episodes: [0, 1]}}\n"
      "  - {name: plain}\n");
  REQUIRE(s.methods.size() == 3);
  CHECK(s.methods[0].name == "DP-ddpm");
  CHECK(s.methods[0].set.as_overrides() == std::vector<std::string>{"sampler.type=ddpm"});
  CHECK(s.methods[1].set.as_overrides() ==
        std::vector<std::string>{"sampler.type=hcp", "sampler.prefix_steps=25",
                                 "eval.video_episodes=[0, 1]"});
  CHECK(s.methods[2].set.empty());
  // The overrides load as command-line ones would.
  const auto e = parse_experiment("name: e\n", s.methods[1].set.as_overrides());
  CHECK(e.sampler.type == "hcp");
  CHECK(e.sampler.prefix_steps.steps == 25);
  CHECK_FALSE(e.sampler.prefix_steps.automatic);
  CHECK(e.eval.video_episodes == std::vector<int>{0, 1});
}

TEST_CASE("pipeline settings: a sweep has one list, an override replaces its values", "[experiment]") {
  auto s = parse_experiment("name: e\nsweep: {method: HCP, sampler.prefix_steps: [0, 5, 10]}\n");
  CHECK(s.sweep.method == "HCP");
  CHECK(s.sweep.key == "sampler.prefix_steps");
  CHECK(s.sweep.values == std::vector<std::string>{"0", "5", "10"});
  // The command line's nested form lands on the same key; the override wins.
  s = parse_experiment("name: e\nsweep: {method: HCP, sampler.prefix_steps: [0, 5, 10]}\n",
                       {"sweep.sampler.prefix_steps=[1,2]"});
  CHECK(s.sweep.values == std::vector<std::string>{"1", "2"});
  CHECK(parse_experiment("name: e\n").sweep.empty());
  // The resolved config writes it back in a form that parses to the same.
  const auto again = hcp::experiment::load_experiment_text(
      hcp::experiment::load_experiment_text("name: e\nsweep: {sampler: {prefix_steps: [3, 4]}}\n",
                                            "e.yaml", {})
          .resolved_yaml(),
      "resolved.yaml", {});
  CHECK(again.settings.sweep.key == "sampler.prefix_steps");
  CHECK(again.settings.sweep.values == std::vector<std::string>{"3", "4"});
}

TEST_CASE("pipeline settings: a list for the swept key on the command line is the sweep's values",
          "[experiment]") {
  hcp::test::TempDir dir;
  const std::string file = (dir.path() / "e.yaml").string();
  hcp::write_file_atomic(dir.path() / "e.yaml",
                         "name: e\nsweep: {method: HCP, sampler.prefix_steps: [0, 5, 10]}\n");
  using hcp::experiment::sweep_overrides;
  CHECK(sweep_overrides(file, {"sampler.prefix_steps=[3,4]", "train.steps=5"}) ==
        std::vector<std::string>{"sweep.sampler.prefix_steps=[3,4]", "train.steps=5"});
  // Another key's list, a plain value and an explicit sweep.* stay as given.
  CHECK(sweep_overrides(file, {"eval.video_episodes=[0]", "sampler.prefix_steps=7"}) ==
        std::vector<std::string>{"eval.video_episodes=[0]", "sampler.prefix_steps=7"});
  CHECK(sweep_overrides(file, {"sweep.sampler.prefix_steps=[1]"}) ==
        std::vector<std::string>{"sweep.sampler.prefix_steps=[1]"});
}

TEST_CASE("pipeline settings: malformed methods and sweeps are refused with the place", "[experiment]") {
  const auto refuses = [](const std::string& yaml, const std::string& fragment) {
    try {
      parse_experiment(yaml);
      FAIL("accepted: " << yaml);
    } catch (const hcp::ConfigError& e) {
      CHECK_THAT(e.what(), Catch::Contains(fragment));
    }
  };
  refuses("name: e\nmethods: [{set: {sampler.type: ddpm}}]\n", "methods: expected a list of methods");
  refuses("name: e\nmethods: [{name: A, sett: {}}]\n", "e.yaml:2");
  refuses("name: e\nmethods: {name: A}\n", "expected a list of methods");
  refuses("name: e\nsweep: {sampler.prefix_steps: 3}\n", "sweep: expected a sweep");
  refuses("name: e\nsweep: {a.b: [1], c.d: [2]}\n", "exactly one list");
  refuses("name: e\ncollect: {episodes: 0}\n", "collect.episodes");
}

TEST_CASE("stage cache: records round-trip, a damaged one reads as absent", "[experiment]") {
  TempDir dir;
  hcp::experiment::StageRecord r;
  r.stage = "teacher";
  r.key = hcp::digest_text("config");
  r.inputs = {{"dataset", "0123456789abcdef"}};
  r.output = "teacher.ckpt";
  r.output_digest = "fedcba9876543210";
  r.seconds = 12.5;
  r.summary = {{"steps", 100}};
  hcp::experiment::write_stage_record(dir.path(), r);
  const auto back = hcp::experiment::read_stage_record(dir.path());
  REQUIRE(back);
  CHECK(back->stage == "teacher");
  CHECK(back->key == r.key);
  CHECK(back->inputs == r.inputs);
  CHECK(back->output == "teacher.ckpt");
  CHECK(back->output_digest == r.output_digest);
  CHECK(back->seconds == 12.5);
  CHECK(back->summary["steps"] == 100);
  CHECK_FALSE(hcp::experiment::read_stage_record(dir.path(), "started.json"));
  dir.write("stage.json", "{\"stage\": \"teacher\", \"key\": ");  // truncated
  CHECK_FALSE(hcp::experiment::read_stage_record(dir.path()));
}

TEST_CASE("stage cache: names and digests", "[experiment]") {
  CHECK(hcp::experiment::slug("HCP w/o t_s*") == "hcp-w-o-t-s");
  CHECK(hcp::experiment::slug("DP-ddpm") == "dp-ddpm");
  CHECK(hcp::experiment::slug("***") == "unnamed");
  // FNV-1a 64 test vectors.
  CHECK(hcp::digest_text("") == "cbf29ce484222325");
  CHECK(hcp::digest_text("a") == "af63dc4c8601ec8c");
  TempDir dir;
  const auto file = dir.write("f.txt", "a");
  CHECK(hcp::digest_file(file) == hcp::digest_text("a"));
  CHECK_THROWS_AS(hcp::digest_file(dir.path() / "missing"), hcp::Error);
}
