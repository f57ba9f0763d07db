// run.seeds' spread table (hcp/experiment/seed_runs.h) from known per-seed results: the mean and
// range over seeds, the pooled rate and its Wilson interval, a method missing from one seed.
#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/eval/wilson_interval.h"
#include "hcp/experiment/seed_runs.h"

namespace {

hcp::experiment::EvaluatedMethod seed_row(const std::string& method, int successes, int nfe) {
  hcp::experiment::EvaluatedMethod m;
  m.task = "Avoiding-Sim";
  m.method = method;
  m.nfe = nfe;
  m.outcome.metrics.episodes = 100;
  m.outcome.metrics.successes = successes;
  m.outcome.metrics.success_rate = successes / 100.0;
  m.outcome.metrics.diversity.entropy_bits = successes / 25.0;
  return m;
}

hcp::experiment::PipelineResult seed_run(int a, int b, int nfe_b) {
  hcp::experiment::PipelineResult r;
  r.results = {seed_row("DP-ddpm", a, 80), seed_row("HCP t_s* auto", b, nfe_b)};
  return r;
}

}  // namespace

TEST_CASE("the seed spread: mean, range and the pooled interval of every row", "[seed_runs]") {
  const std::vector<hcp::experiment::PipelineResult> runs = {
      seed_run(82, 77, 49), seed_run(88, 70, 45), seed_run(79, 81, 52)};
  const auto rows = hcp::experiment::seed_spread(runs);
  REQUIRE(rows.size() == 2);
  const auto& ddpm = rows[0];
  CHECK(ddpm.method == "DP-ddpm");
  CHECK(ddpm.success == std::vector<double>{0.82, 0.88, 0.79});
  CHECK(ddpm.mean == Approx((0.82 + 0.88 + 0.79) / 3));
  CHECK(ddpm.min == Approx(0.79));
  CHECK(ddpm.max == Approx(0.88));
  CHECK(ddpm.successes == 249);
  CHECK(ddpm.episodes == 300);
  const auto w = hcp::eval::wilson_interval(249, 300);
  REQUIRE(w);
  CHECK(ddpm.pooled_low == Approx(w->low));
  CHECK(ddpm.pooled_high == Approx(w->high));
  CHECK(rows[1].nfe_min == 45);
  CHECK(rows[1].nfe_max == 52);

  const std::string md = hcp::experiment::seed_spread_markdown({0, 1, 2}, rows, "q");
  CHECK_THAT(md, Catch::Contains("| Avoiding-Sim | DP-ddpm | 80 | 82, 88, 79 | 83% [79, 88] | "
                                 "83% [78, 87] (249/300) | 3.28, 3.52, 3.16 |"));
  CHECK_THAT(md, Catch::Contains("| HCP t_s* auto | 45-52 | 77, 70, 81 |"));
  CHECK_THAT(md, Catch::Contains("training seeds 0, 1, 2"));
}

TEST_CASE("the seed spread refuses a method missing from one seed's run", "[seed_runs]") {
  std::vector<hcp::experiment::PipelineResult> runs = {seed_run(82, 77, 49), seed_run(88, 70, 45)};
  runs[1].results.pop_back();
  CHECK_THROWS_WITH(hcp::experiment::seed_spread(runs),
                    Catch::Contains("'HCP t_s* auto'") && Catch::Contains("missing"));
}
