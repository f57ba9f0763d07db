#include <catch2/catch.hpp>

#include <cmath>

#include "hcp/core/error.h"
#include "hcp/eval/diversity.h"

using hcp::eval::mode_diversity;

TEST_CASE("uniform over all modes reaches the ceilings", "[diversity]") {
  std::vector<int> modes;
  for (int k = 0; k < 96; ++k) modes.push_back(k % 24);
  const auto d = mode_diversity(modes, 24);
  CHECK(d.episodes == 96);
  CHECK(d.distinct_modes == 24);
  CHECK(d.entropy_bits == Approx(std::log2(24.0)));
  CHECK(d.entropy_d3il == Approx(1.0));
  CHECK(d.histogram == std::vector<int>(24, 4));
}

TEST_CASE("entropy of skewed and degenerate distributions", "[diversity]") {
  const auto one = mode_diversity({5, 5, 5}, 24);
  CHECK(one.entropy_bits == 0.0);
  CHECK(one.entropy_d3il == 0.0);
  CHECK(one.distinct_modes == 1);
  CHECK(one.histogram[5] == 3);

  const auto two = mode_diversity({1, 2, 1, 2, -1}, 24);
  CHECK(two.entropy_bits == Approx(1.0));
  CHECK(two.entropy_d3il == Approx(std::log(2.0) / std::log(24.0)));
  CHECK(two.unlabelled == 1);
  CHECK(two.episodes == 4);

  // p = (1/2, 1/4, 1/4): 1.5 bits.
  const auto three = mode_diversity({0, 0, 3, 7}, 8);
  CHECK(three.entropy_bits == Approx(1.5));
  CHECK(three.entropy_d3il == Approx(1.5 * std::log(2.0) / std::log(8.0)));

  const auto none = mode_diversity({}, 24);
  CHECK(none.episodes == 0);
  CHECK(none.entropy_bits == 0.0);
  CHECK(none.distinct_modes == 0);
  CHECK_THROWS_AS(mode_diversity({24}, 24), hcp::Error);
  CHECK_THROWS_AS(mode_diversity({-2}, 24), hcp::Error);
  CHECK_THROWS_AS(mode_diversity({0}, 0), hcp::Error);
}
