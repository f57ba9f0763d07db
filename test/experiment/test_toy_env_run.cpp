// A new env from outside envs/ runs through every stage of `hcp run` (docs/architecture.md, "How
// to add an env"): the toy env of test/envs/toy/toy_reach.h, registered by one call, with no
// settings section, no renderer and no mode labeller, goes through collection, a tiny teacher,
// the distillation and two evaluations, and the report names it; nothing is drawn.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "envs/env_registry.h"
#include "hcp/experiment/pipeline.h"
#include "test/envs/toy/toy_reach.h"
#include "test/support/temp_dir.h"
#include "test/support/tiny_configs.h"

namespace fs = std::filesystem;

namespace {

std::string toy_experiment_yaml(const fs::path& root) {
  return "name: toy_reach_run\n"
         "runtime: {device: cpu, threads: 1, seed: 1}\n"
         "run: {root: '" +
         root.string() +
         "'}\n"
         "env: {type: toy_reach}\n"
         "collect: {episodes: 6, seed: 3}\n"
         "dataset: {obs_keys: [state]}\n" +
         hcp::test::tiny_policy_yaml() +
         "train: {steps: 6, batch_size: 16, lr: 3.0e-3, warmup_steps: 2, log_every: 1, "
         "checkpoint_every: 3}\n"
         "distill: {steps: 4, batch_size: 16, warmup_steps: 1, log_every: 1, val_every: 2, "
         "checkpoint_every: 2}\n"
         "eval: {episodes: 3, num_envs: 2, seed: 5, video_episodes: [0]}\n"
         "tasks: [{name: Toy-Reach}]\n"
         "methods:\n"
         "  - {name: DP-ddpm, set: {sampler: {type: ddpm, num_inference_steps: 0}}}\n"
         "  - {name: HCP, set: {sampler: {type: hcp, prefix_steps: 5}}}\n";
}

nlohmann::json read_json(const fs::path& path) {
  std::ifstream in(path);
  REQUIRE(in.good());
  return nlohmann::json::parse(in);
}

}  // namespace

TEST_CASE(
    "an env registered from the test folder runs through hcp run: collect, train, "
    "distill, eval",
    "[experiment][envs]") {
  hcp::test::toy_reach::register_toy_reach();
  hcp::test::TempDir dir;
  const fs::path file = dir.write("toy.yaml", toy_experiment_yaml(dir.path() / "runs"));
  const hcp::experiment::PipelineResult r = hcp::experiment::run_pipeline({file.string(), {}}, {});

  // Every stage ran: dataset, teacher, student, two evaluations.
  std::string kinds;
  for (const hcp::experiment::StageStatus& s : r.stages) kinds += s.kind + " ";
  INFO("stages: " << kinds);
  CHECK(r.stages_run == 5);
  CHECK(kinds == "dataset teacher student eval eval ");

  // The dataset holds the toy's demonstrations; the expert reaches its goal.
  const fs::path dataset = r.artifacts.at(0).dataset;
  CHECK(fs::is_regular_file(dataset));
  CHECK_FALSE(fs::exists(dataset.parent_path() / "demos.png"));  // not drawn
  const nlohmann::json collected = read_json(dataset.parent_path() / "stage.json")["summary"];
  CHECK(collected["demos"] == 6);
  CHECK(collected["expert_success_rate"] == 1.0);
  CHECK(collected["modes"] == 1);  // one mode: the labeller's default

  REQUIRE(r.results.size() == 2);
  for (const hcp::experiment::EvaluatedMethod& m : r.results) {
    INFO("method " << m.method);
    CHECK(m.task == "Toy-Reach");
    const nlohmann::json eval = read_json(m.folder / "eval.json");
    CHECK(eval["env"] == "toy_reach");
    CHECK(eval["episodes"].size() == 3);
    CHECK(m.outcome.metrics.episodes == 3);
    // One mode (no labeller): a successful episode is mode 0, and no figure or video exists.
    CHECK(m.outcome.metrics.diversity.distinct_modes <= 1);
    for (const auto& e : eval["episodes"]) CHECK(e["steps"].get<int>() >= 1);
    CHECK_FALSE(fs::exists(m.folder / "rollouts.png"));
    CHECK_FALSE(fs::exists(m.folder / "videos"));
  }
  CHECK(r.results[0].nfe == 20);
  CHECK(r.results[1].nfe == 6);
  CHECK_THAT(r.results_markdown, Catch::Contains("Toy-Reach"));
  CHECK_THAT(r.results_markdown, Catch::Contains("| HCP | 6 |"));
  CHECK(fs::is_regular_file(r.folder / "report.md"));

  // A rerun reuses every stage.
  const hcp::experiment::PipelineResult again =
      hcp::experiment::run_pipeline({file.string(), {}}, {});
  CHECK(again.stages_run == 0);
  CHECK(again.results_markdown == r.results_markdown);
}

TEST_CASE("an env without an expert or labeller: one mode, and collecting says what to do",
          "[envs]") {
  hcp::envs::EnvFactory factory;
  factory.make_env = [](const hcp::envs::EnvSettings&) {
    return std::make_unique<hcp::test::toy_reach::ToyReachEnv>("toy_reach_bare");
  };
  hcp::envs::register_env("toy_reach_bare", std::move(factory), "the toy env without an expert");
  hcp::envs::EnvSettings settings;
  settings.type = "toy_reach_bare";
  const auto labeller = hcp::envs::make_labeller(settings);
  CHECK(labeller->num_modes() == 1);
  CHECK(labeller->label({}).mode == 0);
  CHECK_THROWS_WITH(
      hcp::envs::make_expert(settings),
      Catch::Contains("env 'toy_reach_bare' has no expert") && Catch::Contains("dataset.path"));
  const auto env = hcp::envs::make_env(settings);
  CHECK(env->render().empty());
  CHECK(env->trace().empty());
  CHECK(env->render_paths({}, {}, 64).empty());
}
