// run.seeds as a user meets it (docs/experiments.md, "Seed-to-seed spread"): the tiny pipeline of
// experiments/numerics_pin.yaml over two training seeds gives one experiment folder per seed,
// shares the dataset, prints the spread table, and each seed's results equal a run of that seed
// alone; --only and --emit are refused with seeds in one line.
#include <catch2/catch.hpp>
#include <filesystem>
#include <string>

#include "test/support/cli_checks.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"

namespace fs = std::filesystem;
using namespace hcp::test;

namespace {

std::string seeds_experiment() {
  return "'" + (fs::path(HCP_SOURCE_DIR) / "experiments" / "numerics_pin.yaml").string() + "'";
}

}  // namespace

TEST_CASE("hcp run with run.seeds: a pipeline per seed and the spread table", "[cli][seeds]") {
  TempDir dir;
  const auto r = run_hcp("run " + seeds_experiment() + " run.seeds=[4,5]", dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("seed 4: 6 stage(s) ran, 0 cached"));
  CHECK_THAT(r.out, Catch::Contains("seed 5: 5 stage(s) ran, 1 cached"));  // the dataset
  CHECK_THAT(r.out, Catch::Contains("| Task | Method | NFE | Acc. per seed | Mean [min, max] |"));
  CHECK_THAT(r.out, Catch::Contains("| Avoiding-Sim | HCP 5+1 | 6 |"));
  const fs::path runs = dir.path() / "runs";
  CHECK(fs::is_regular_file(runs / "numerics_pin" / "seeds.md"));
  const std::string csv = read_text(runs / "numerics_pin" / "seeds.csv");
  CHECK_THAT(csv, Catch::StartsWith("task,method,seed,nfe,successes,episodes,success_rate"));
  CHECK_THAT(csv, Catch::Contains("Avoiding-Sim,HCP 5+1,4,6,") &&
                      Catch::Contains("Avoiding-Sim,HCP 5+1,5,6,"));
  for (const char* seed : {"4", "5"}) {
    CHECK(fs::is_regular_file(runs / (std::string("numerics_pin_seed") + seed) / "results.csv"));
  }
  // Seed 5 of the seeds run is the experiment run with runtime.seed=5 alone: the same weights,
  // episodes and results (its digest), though its stages live elsewhere.
  const auto alone =
      run_hcp("run " + seeds_experiment() + " runtime.seed=5 run.root=alone", dir.path());
  INFO(alone.err);
  REQUIRE(alone.exit_code == 0);
  CHECK(read_text(dir.path() / "alone" / "numerics_pin" / "digest.json").substr(0, 40) ==
        read_text(runs / "numerics_pin_seed5" / "digest.json").substr(0, 40));
  CHECK(quality_columns(read_text(dir.path() / "alone" / "numerics_pin" / "results.csv")) ==
        quality_columns(read_text(runs / "numerics_pin_seed5" / "results.csv")));
  // A rerun reuses every stage of every seed and prints the same table.
  const auto again = run_hcp("run " + seeds_experiment() + " run.seeds=[4,5]", dir.path());
  REQUIRE(again.exit_code == 0);
  CHECK_THAT(again.out, Catch::Contains("seed 5: 0 stage(s) ran, 6 cached"));
  CHECK(again.out.substr(again.out.find("*numerics_pin: success")) ==
        r.out.substr(r.out.find("*numerics_pin: success")));
}

TEST_CASE("hcp run with run.seeds refuses --only and --emit in one line", "[cli][seeds]") {
  TempDir dir;
  const auto only = run_hcp(
      "run " + seeds_experiment() + " run.seeds=[1,2] --only avoiding-sim/teacher-0123456789ab",
      dir.path());
  CHECK(only.exit_code == 2);
  check_one_line_error(only, "--only with run.seeds");
  const auto emit =
      run_hcp("run " + seeds_experiment() + " run.seeds=[1,2] --emit slurm", dir.path());
  CHECK(emit.exit_code == 2);
  check_one_line_error(emit, "--emit with run.seeds");
  CHECK_FALSE(fs::exists(dir.path() / "runs"));
}
