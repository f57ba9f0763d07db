// The switch time t_s* as a user meets it: `hcp run` with sampler.prefix_steps: auto selects it
// in a stage of its own between the teacher and the evaluations (cached, keyed by the switch
// section), as the median over switch.seeds (3 here, the default), and `hcp switch-time` does
// the same for a given teacher checkpoint.
#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "test/support/cli_checks.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"
#include "test/support/tiny_configs.h"

namespace fs = std::filesystem;
using namespace hcp::test;

namespace {

const std::string kAutoExperiment = hcp::test::tiny_avoiding_pipeline_yaml(
    "tiny_switch",
    "switch: {samples: 32, observations: 2, k_max: 3, window: 2, grid_points: 64, tau: 0.05, "
    "eta: 0.99, gamma: 0.9, fallback_prefix: 7}\n"
    "eval: {episodes: 2, num_envs: 2, max_steps: 8, seed: 5, latency_calls: 0}\n"
    "tasks: [{name: Avoiding-Sim}]\n"
    "methods:\n"
    "  - {name: HCP, set: {sampler: {type: hcp, prefix_steps: auto}}}\n");

fs::path only_folder(const fs::path& parent, const std::string& prefix) {
  fs::path found;
  int n = 0;
  for (const auto& entry : fs::directory_iterator(parent)) {
    if (entry.path().filename().string().rfind(prefix, 0) == 0) {
      found = entry.path();
      ++n;
    }
  }
  REQUIRE(n == 1);
  return found;
}

// The run folder `hcp switch-time` printed as its last line (relative to where it ran).
fs::path printed_folder(const fs::path& dir, const std::string& stdout_text) {
  const std::string out = stdout_text.substr(0, stdout_text.find_last_not_of('\n') + 1);
  return dir / out.substr(out.rfind('\n') + 1);
}

}  // namespace

TEST_CASE("hcp run: prefix_steps auto selects t_s* in a cached stage and evaluates with it",
          "[cli][switch]") {
  TempDir dir;
  dir.write("e.yaml", kAutoExperiment);
  const auto first = run_hcp("run e.yaml", dir.path());
  INFO(first.err);
  REQUIRE(first.exit_code == 0);
  CHECK_THAT(first.err, Catch::Contains("[3/5] Avoiding-Sim: switch time: running"));
  CHECK_THAT(first.out, Catch::Contains("5 stage(s) ran, 0 cached"));
  CHECK_THAT(first.out, Catch::Contains("Switch time (sampler.prefix_steps: auto):"));

  const fs::path task = dir.path() / "runs/tiny_switch/avoiding-sim";
  const fs::path sw = only_folder(task, "switch-");
  for (const char* f :
       {"switch_time.json", "curves.csv", "phases.png", "config.yaml", "stage.json"}) {
    CHECK(fs::is_regular_file(sw / f));
  }
  const auto result = nlohmann::json::parse(read_text(sw / "switch_time.json"));
  const std::int64_t prefix = result.at("prefix_steps").get<std::int64_t>();
  CHECK(result.at("chain_steps") == 20);
  CHECK(result.at("observations") == 2);
  CHECK(prefix >= 0);
  CHECK(prefix < 20);
  if (!result.at("found").get<bool>()) CHECK(prefix == 7);
  // three selections; N_s is their (lower) median, and seed 0 is switch.seed itself
  const nlohmann::json& per_seed = result.at("per_seed");
  REQUIRE(per_seed.size() == 3);
  CHECK(per_seed[0].at("seed") == 0);
  std::vector<std::int64_t> prefixes;
  for (const auto& r : per_seed) prefixes.push_back(r.at("prefix_steps").get<std::int64_t>());
  const std::int64_t median_seed = result.at("median_seed").get<std::int64_t>();
  CHECK(prefixes.at(static_cast<size_t>(median_seed)) == prefix);
  CHECK(per_seed[static_cast<size_t>(median_seed)].at("t_switch") == result.at("t_switch"));
  std::vector<std::int64_t> sorted = prefixes;
  std::sort(sorted.begin(), sorted.end());
  CHECK(sorted[1] == prefix);
  CHECK(result.at("prefix_min") == sorted.front());
  CHECK(result.at("prefix_max") == sorted.back());
  CHECK_THAT(first.out, Catch::Contains("Avoiding-Sim N_s = " + std::to_string(prefix) +
                                        ", range " + std::to_string(sorted.front()) + ".." +
                                        std::to_string(sorted.back()) + " over 3 seeds"));
  // one header and one row per chain step, in sampling order (t = 19 first)
  const std::string csv = read_text(sw / "curves.csv");
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 21);
  CHECK(csv.rfind("step,t,noise_share,k,gap,gap_smoothed,change\n0,19,", 0) == 0);
  // curves.csv is the median seed's; every seed's is kept too
  CHECK(read_text(sw / ("curves_seed" + std::to_string(median_seed) + ".csv")) == csv);
  for (const char* f : {"curves_seed0.csv", "curves_seed1.csv", "curves_seed2.csv"}) {
    CHECK(fs::is_regular_file(sw / f));
  }
  // the evaluation ran with the selected prefix: NFE = N_s + 1
  const fs::path ev = only_folder(task, "eval-hcp-");
  CHECK_THAT(read_text(ev / "config.yaml"),
             Catch::Contains("prefix_steps: " + std::to_string(prefix)));
  const auto evaluation = nlohmann::json::parse(read_text(ev / "eval.json"));
  CHECK(evaluation.at("metrics").at("nfe").get<double>() == static_cast<double>(prefix + 1));
  CHECK_THAT(read_text(dir.path() / "runs/tiny_switch/report.md"),
             Catch::Contains("figures/switch_avoiding-sim_0.png"));

  const auto second = run_hcp("run e.yaml", dir.path());
  REQUIRE(second.exit_code == 0);
  CHECK_THAT(second.out, Catch::Contains("0 stage(s) ran, 5 cached"));

  SECTION("a changed switch section reruns the selection, the student and the evaluation only") {
    // The student is trained around the method's jump time t_s* (distill.t_sampling: windows),
    // so it follows the selection; the dataset and the teacher are reused.
    const auto r = run_hcp("run e.yaml switch.gamma=0.8", dir.path());
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.out, Catch::Contains("3 stage(s) ran, 2 cached"));
  }
  SECTION("hcp switch-time on the teacher gives the same t_s* (fixed seed)") {
    const fs::path teacher = only_folder(task, "teacher-") / "teacher.ckpt";
    const std::string command =
        "switch-time e.yaml --teacher " + teacher.string() +
        " dataset.path=" + (only_folder(task, "dataset-") / "demos.h5").string();
    const auto r = run_hcp(command, dir.path());
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const fs::path folder = printed_folder(dir.path(), r.out);
    const auto again = nlohmann::json::parse(read_text(folder / "switch_time.json"));
    CHECK(again.at("prefix_steps") == result.at("prefix_steps"));
    CHECK(again.at("t_switch") == result.at("t_switch"));
    CHECK(again.at("per_seed") == result.at("per_seed"));
    CHECK_THAT(r.out,
               Catch::Contains(result.at("found").get<bool>() ? "t_s* = " : "fallback prefix"));
    CHECK_THAT(r.out, Catch::Contains("; median over 3 seeds, N_s "));
    CHECK(read_text(folder / "curves.csv") == csv);

    // On 2 threads the (seed, observation) chains run side by side: the same curves, byte for byte
    const auto two = run_hcp(command + " runtime.threads=2", dir.path());
    INFO(two.err);
    REQUIRE(two.exit_code == 0);
    const fs::path parallel = printed_folder(dir.path(), two.out);
    const auto side_by_side = nlohmann::json::parse(read_text(parallel / "switch_time.json"));
    CHECK(side_by_side.at("per_seed") == result.at("per_seed"));
    CHECK(read_text(parallel / "curves.csv") == csv);
    for (const char* f : {"curves_seed0.csv", "curves_seed1.csv", "curves_seed2.csv"}) {
      CHECK(read_text(parallel / f) == read_text(sw / f));
    }

    // switch.seeds: 1 is the single selection: seed 0 of the three, its curves byte for byte
    const auto one = run_hcp(command + " switch.seeds=1", dir.path());
    INFO(one.err);
    REQUIRE(one.exit_code == 0);
    const fs::path single = printed_folder(dir.path(), one.out);
    const auto alone = nlohmann::json::parse(read_text(single / "switch_time.json"));
    REQUIRE(alone.at("per_seed").size() == 1);
    CHECK(alone.at("per_seed")[0] == per_seed[0]);
    CHECK(alone.at("prefix_steps") == per_seed[0].at("prefix_steps"));
    CHECK(alone.at("t_switch") == per_seed[0].at("t_switch"));
    CHECK(alone.at("found") == per_seed[0].at("found"));
    CHECK(read_text(single / "curves.csv") == read_text(sw / "curves_seed0.csv"));
    CHECK_FALSE(fs::exists(single / "curves_seed0.csv"));
    CHECK_THAT(one.out, !Catch::Contains("median over"));
  }
  SECTION("observations from env resets and one chunk element as the feature") {
    const fs::path teacher = only_folder(task, "teacher-") / "teacher.ckpt";
    const auto r = run_hcp("switch-time e.yaml --teacher " + teacher.string() +
                               " switch.source=env switch.feature=element switch.element=3",
                           dir.path());
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.out, Catch::Contains("2 observations x 32 chains"));
  }
}

TEST_CASE("hcp switch-time and prefix_steps auto: bad input is one line", "[cli][switch]") {
  TempDir dir;
  dir.write("e.yaml", kAutoExperiment);
  SECTION("no teacher") {
    const auto r = run_hcp("switch-time e.yaml", dir.path());
    CHECK(r.exit_code != 0);
    CHECK_THAT(r.err, Catch::Contains("--teacher"));
  }
  SECTION("a checkpoint that does not exist") {
    const auto r = run_hcp("switch-time e.yaml --teacher nowhere.ckpt", dir.path());
    CHECK(r.exit_code != 0);
    hcp::test::check_one_line_error(r, "nowhere.ckpt");
  }
  SECTION("a bad switch value") {
    const auto r = run_hcp("switch-time e.yaml --teacher x.ckpt switch.source=file", dir.path());
    CHECK(r.exit_code == 2);
    hcp::test::check_one_line_error(r, "switch.source");
  }
  SECTION("prefix_steps takes a number or auto") {
    const auto r = run_hcp("run e.yaml sampler.prefix_steps=soon --dry-run", dir.path());
    CHECK(r.exit_code == 2);
    hcp::test::check_one_line_error(r, "a number of steps >= 0, or auto");
  }
  CHECK_FALSE(fs::exists(dir.path() / "runs"));
}
