// `hcp info schedule`: the CSV of the schedule and its sigma alignment, 17 significant digits.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/diffusion/schedule_csv.h"
#include "test/diffusion/reference_schedules.h"
#include "test/support/skip.h"

using hcp::diffusion::DdpmScheduler;
using hcp::diffusion::NoiseScheduleSettings;

namespace {

std::vector<std::vector<std::string>> split_csv(const std::string& csv) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream lines(csv);
  std::string line;
  while (std::getline(lines, line)) {
    std::vector<std::string> cells;
    std::istringstream cellstream(line);
    std::string cell;
    while (std::getline(cellstream, cell, ',')) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

}  // namespace

TEST_CASE("schedule_csv lists t, beta, alphas_cumprod, alpha, sigma per step",
          "[diffusion][shared]") {
  NoiseScheduleSettings s;
  s.num_train_timesteps = 80;
  const DdpmScheduler ddpm(s);
  const std::string csv = hcp::diffusion::schedule_csv(ddpm);
  CHECK(csv.back() == '\n');
  const auto rows = split_csv(csv);
  REQUIRE(rows.size() == 81);
  CHECK(rows[0] == std::vector<std::string>{"t", "beta", "alphas_cumprod", "alpha", "sigma"});
  for (size_t t = 0; t < 80; ++t) {
    REQUIRE(rows[t + 1].size() == 5);
    CHECK(rows[t + 1][0] == std::to_string(t));
    // 17 significant digits round-trip float64 exactly.
    CHECK(std::strtod(rows[t + 1][1].c_str(), nullptr) == ddpm.tables().betas[t]);
    CHECK(std::strtod(rows[t + 1][2].c_str(), nullptr) == ddpm.tables().alphas_cumprod[t]);
  }
  CHECK(rows[80][1] == "0.999");  // the capped last beta (%.17g drops trailing zeros)

  const auto reference = hcp::diffusion::test::load_reference_schedules();
  if (!reference) {
    HCP_SKIP_UNLESS_CI(hcp::diffusion::test::kReferenceSkipped);
  }
  for (const auto& ref : *reference) {
    if (ref.name != "squaredcos_cap_v2_K80") continue;
    for (size_t t = 0; t < 80; ++t) {
      INFO("t = " << t);
      const double alpha = std::strtod(rows[t + 1][3].c_str(), nullptr);
      const double sigma = std::strtod(rows[t + 1][4].c_str(), nullptr);
      CHECK(std::abs(alpha - ref.alpha[t]) <= 1e-12);
      CHECK(std::abs(sigma - ref.sigma[t]) <= 1e-12 * std::max(1.0, ref.sigma[t]));
    }
  }
}
