#include <algorithm>
#include <catch2/catch.hpp>
#include <fstream>
#include <nlohmann/json.hpp>

#include "envs/avoiding/avoiding_geometry.h"
#include "envs/avoiding/avoiding_modes.h"
#include "hcp/core/error.h"
#include "hcp/data/d3il_import.h"
#include "test/support/skip.h"
#include "test/support/temp_dir.h"

namespace av = hcp::envs::avoiding;

namespace {

std::vector<hcp::task::Observation> observations(const hcp::task::Path2& c) {
  std::vector<hcp::task::Observation> out;
  for (const auto& p : c) {
    out.push_back({{"state", {{4}, {0.0f, 0.0f, static_cast<float>(p.x), static_cast<float>(p.y)}}}});
  }
  return out;
}

// A path from the start to y 0.4 that holds x = xs[r] around row r.
hcp::task::Path2 synthetic(const double xs[3]) {
  hcp::task::Path2 path;
  for (double y = -0.28; y <= 0.40; y += 0.005) {
    const double x = y < -0.01 ? xs[0] : y < 0.17 ? xs[1] : xs[2];
    path.push_back({x, y});
  }
  return path;
}

}  // namespace

TEST_CASE("D3IL's rule labels each sample demonstration with its expected rows",
          "[avoiding][shared]") {
  const auto shared = hcp::test::shared_dir();
  if (shared.empty()) {
    HCP_SKIP_UNLESS_CI("../shared is absent: the D3IL sample check did not run");
  }
  const auto dir = shared / "data" / "d3il_avoiding_sample";
  std::ifstream in(dir / "expected.json");
  REQUIRE(in.good());
  const nlohmann::json expected = nlohmann::json::parse(in);
  REQUIRE(expected.size() == 8);
  const av::AvoidingModeLabeller labeller;
  for (const auto& [file, facts] : expected.items()) {
    INFO(file);
    const hcp::data::D3ilDemo demo = hcp::data::read_d3il_demo(dir / file);
    std::vector<hcp::task::Observation> obs;  // float32, as the dataset and the env hold them
    for (std::int64_t t = 0; t < demo.steps; ++t) {
      hcp::task::ObsArray s{{4}, {}};
      for (int d = 0; d < 4; ++d) s.data.push_back(static_cast<float>(demo.obs[t * 4 + d]));
      obs.push_back({{"state", s}});
    }
    const hcp::task::ModeLabel label = labeller.label(obs);
    const std::vector<int> rows = facts.at("mode_rows").get<std::vector<int>>();
    CHECK(label.choices == rows);
    CHECK(label.mode == (rows[0] * 3 + rows[1]) * 4 + rows[2]);
  }
}

TEST_CASE("synthetic paths through every gap give all 24 modes", "[avoiding]") {
  const double centres[3][4] = {{0.44, 0.56}, {0.36, 0.50, 0.64}, {0.30, 0.425, 0.575, 0.70}};
  const av::AvoidingModeLabeller labeller;
  REQUIRE(labeller.num_modes() == 24);
  std::vector<int> seen;
  for (int mode = 0; mode < 24; ++mode) {
    const av::RowChoices rows = av::rows_of(mode);
    const double xs[3] = {centres[0][rows[0]], centres[1][rows[1]], centres[2][rows[2]]};
    const hcp::task::ModeLabel label = labeller.label(observations(synthetic(xs)));
    INFO("mode " << mode);
    CHECK(label.mode == mode);
    CHECK(label.choices == std::vector<int>(rows.begin(), rows.end()));
    CHECK(label.name == av::mode_name(mode));
    CHECK(av::mode_of(rows) == mode);
    seen.push_back(label.mode);
  }
  std::sort(seen.begin(), seen.end());
  CHECK(std::unique(seen.begin(), seen.end()) == seen.end());
  CHECK(av::mode_name(0) == "R1-L R2-L R3-0");
  CHECK(av::mode_name(23) == "R1-R R2-R R3-3");
  CHECK(av::mode_name(-1) == "none");
  CHECK_THROWS_AS(av::rows_of(24), hcp::Error);
}

TEST_CASE("each row is decided at the first position in its window", "[avoiding]") {
  // Row 1 is entered at x 0.45 (left of 0.5) and the path then moves right within the window.
  hcp::task::Path2 path{{0.45, -0.20}, {0.45, -0.129}, {0.56, -0.10}, {0.56, 0.05},
                       {0.50, 0.08},  {0.70, 0.20},   {0.70, 0.259}, {0.60, 0.26}};
  CHECK(av::row_choices(path) == (av::RowChoices{0, 1, 2}));
  // Row 3 needs y >= 0.26: 0.259 does not decide it.
  path.pop_back();
  CHECK(av::row_choices(path) == (av::RowChoices{0, 1, -1}));
  const av::AvoidingModeLabeller labeller;
  CHECK(labeller.label(observations(path)).mode == -1);
  // Exactly on a boundary: undecided, as in D3IL.
  CHECK(av::row_choices({{0.5, -0.10}})[0] == -1);
  CHECK_THROWS_AS(labeller.label({{{"pos", {{2}, {0.f, 0.f}}}}}), hcp::Error);
}
