// `hcp eval` as a user runs it on Avoiding: collect a few demos, train a tiny teacher, evaluate it
// through the vectorized runner; metrics, figure and video in the run folder; one-line errors.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <filesystem>

#include "test/support/cli_checks.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"
#include "test/support/toy_dataset.h"

namespace fs = std::filesystem;
using namespace hcp::test;

namespace {

// The last line of a command's stdout (the run folder).
std::string last_line(std::string out) {
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out.substr(out.rfind('\n') == std::string::npos ? 0 : out.rfind('\n') + 1);
}

// Episode records without their wall times.
nlohmann::json outcomes(nlohmann::json episodes) {
  for (auto& e : episodes) e.erase("wall_s");
  return episodes;
}

}  // namespace

TEST_CASE("hcp eval: rollouts of a trained teacher in Avoiding, metrics, figure, video",
          "[cli][eval]") {
  TempDir dir;
  auto r = run_hcp("collect avoiding --episodes 4 --seed 3 --out demos.h5", dir.path());
  REQUIRE(r.exit_code == 0);
  const fs::path yaml = dir.write(
      "e.yaml", hcp::test::tiny_teacher_yaml(dir.path() / "demos.h5",
                                             "run: {root: runs}\n"
                                             "env: {type: avoiding}\n"
                                             "sampler: {type: ddim, num_inference_steps: 3}\n"
                                             "eval: {episodes: 3, num_envs: 2, max_steps: 12, "
                                             "seed: 5, video_episodes: [1]}\n"));
  r = run_hcp("train e.yaml train.steps=5 dataset.obs_keys=[state]", dir.path());
  REQUIRE(r.exit_code == 0);
  const fs::path teacher = fs::path(last_line(r.out)) / "teacher.ckpt";
  REQUIRE(fs::exists(dir.path() / teacher));

  r = run_hcp("eval e.yaml --teacher " + teacher.string(), dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("ddim"));
  const fs::path run = dir.path() / last_line(r.out);
  REQUIRE(fs::exists(run / "eval.json"));
  const auto report = nlohmann::json::parse(read_text(run / "eval.json"));
  CHECK(report["metrics"]["episodes"] == 3);
  CHECK(report["metrics"]["nfe"] == 3.0);
  REQUIRE(report["episodes"].size() == 3);
  for (const auto& e : report["episodes"]) {
    CHECK(e["steps"].get<int>() <= 12);  // max_steps
    CHECK(e["nfe"].get<int>() == 3 * e["policy_calls"].get<int>());
  }
#ifdef HCP_WITH_OPENCV
  CHECK(fs::file_size(run / "rollouts.png") > 1000);
  CHECK(fs::exists(run / "videos" / "episode_1.mp4"));
  CHECK_FALSE(fs::exists(run / "videos" / "episode_0.mp4"));
#endif

  // The same seed gives the same episodes.
  r = run_hcp("eval e.yaml --teacher " + teacher.string(), dir.path());
  REQUIRE(r.exit_code == 0);
  const auto again = nlohmann::json::parse(read_text(dir.path() / last_line(r.out) / "eval.json"));
  CHECK(outcomes(again["episodes"]) == outcomes(report["episodes"]));

  SECTION("bad input: one line, exit code, no run folder") {
    const auto before = std::distance(fs::recursive_directory_iterator(dir.path() / "runs"),
                                      fs::recursive_directory_iterator());
    r = run_hcp("eval e.yaml", dir.path());
    CHECK(r.exit_code == 2);
    check_one_line_error(r, "needs --teacher CKPT or --student CKPT");
    r = run_hcp("eval e.yaml sampler.type=hcp --teacher " + teacher.string(), dir.path());
    CHECK(r.exit_code != 0);
    check_one_line_error(r, "student");
    r = run_hcp("eval e.yaml eval.episodez=3 --teacher " + teacher.string(), dir.path());
    CHECK(r.exit_code == 2);
    check_one_line_error(r, "did you mean 'eval.episodes'");
    const auto after = std::distance(fs::recursive_directory_iterator(dir.path() / "runs"),
                                     fs::recursive_directory_iterator());
    CHECK(after == before);
  }
}
