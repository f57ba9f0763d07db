// The switch-time rule's numerical core (docs/switch_time.md, the paper's Sec. IV-C): 1-D
// Gaussian mixtures by EM with the BIC choice, Scott's KDE and the density change, the first
// principal component, the moving average, the rule itself and the median over several seeds.
// Samples come from std::mt19937_64 with a Box-Muller of our own (std::normal_distribution is
// implementation-defined).
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/core/seeding.h"
#include "hcp/switching/density_change.h"
#include "hcp/switching/gaussian_mixture.h"
#include "hcp/switching/principal_component.h"
#include "hcp/switching/selection_seeds.h"
#include "hcp/switching/switch_rule.h"

namespace sw = hcp::switching;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Standard normals by Box-Muller on 53-bit uniforms, u1 in (0, 1].
class Normal {
 public:
  explicit Normal(std::uint64_t seed) : rng_(seed) {}
  double operator()() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - uniform();
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * kPi * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * kPi * u2);
  }

 private:
  double uniform() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }
  std::mt19937_64 rng_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

std::vector<double> gaussian(Normal& normal, int n, double mean, double stddev) {
  std::vector<double> x(static_cast<size_t>(n));
  for (double& v : x) v = mean + stddev * normal();
  return x;
}

std::vector<double> two_gaussians(std::uint64_t seed, int n_each, double a, double b, double s) {
  Normal normal(seed);
  std::vector<double> x = gaussian(normal, n_each, a, s);
  const std::vector<double> y = gaussian(normal, n_each, b, s);
  x.insert(x.end(), y.begin(), y.end());
  return x;
}

// Forward-noised features x_t = sqrt(ac) x0 + sqrt(1 - ac) eps of a bimodal x0 (modes +-1), in
// sampling order t = steps-1 .. 0 with a linear alphas_cumprod from ~0 to ~1.
struct Chain {
  std::vector<std::vector<double>> features;
  std::vector<int> t;
  std::vector<double> alphas_cumprod;
};

Chain synthetic_chain(int steps, int n, std::uint64_t seed) {
  Normal normal(seed);
  std::vector<double> x0(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) x0[static_cast<size_t>(i)] = (i % 2 ? 1.0 : -1.0) + 0.1 * normal();
  Chain chain;
  for (int t = steps - 1; t >= 0; --t) {
    const double ac = 1.0 - (static_cast<double>(t) + 0.5) / static_cast<double>(steps);
    std::vector<double> x(x0.size());
    for (size_t i = 0; i < x0.size(); ++i) {
      x[i] = std::sqrt(ac) * x0[i] + std::sqrt(1.0 - ac) * normal();
    }
    chain.features.push_back(x);
    chain.t.push_back(t);
    chain.alphas_cumprod.push_back(ac);
  }
  return chain;
}

}  // namespace

TEST_CASE("two well-separated Gaussians give K = 2 and a gap close to their distance", "[switch]") {
  const std::vector<double> x = two_gaussians(7, 300, -3.0, 3.0, 0.5);
  const sw::MixtureSelection selection = sw::select_mixture(x, 4, {});
  CHECK(selection.k == 2);
  REQUIRE(selection.mixture.components() == 2);
  CHECK(selection.mixture.means[0] < selection.mixture.means[1]);
  CHECK(selection.mixture.means[0] == Approx(-3.0).margin(0.1));
  CHECK(selection.mixture.means[1] == Approx(3.0).margin(0.1));
  CHECK(selection.mixture.weights[0] == Approx(0.5).margin(0.02));
  CHECK(selection.mixture.variances[0] == Approx(0.25).margin(0.05));
  CHECK(selection.mixture.converged);
  CHECK(sw::smallest_mean_gap(selection.mixture) == Approx(6.0).margin(0.15));
  REQUIRE(selection.bic.size() == 4);
  CHECK(selection.bic[1] < selection.bic[0]);
  CHECK(selection.bic[1] <= selection.bic[2]);
  CHECK(selection.bic[1] <= selection.bic[3]);
  // BIC = -2 logL + (3K - 1) ln n.
  CHECK(selection.mixture.bic ==
        Approx(-2.0 * selection.mixture.log_likelihood + 5.0 * std::log(600.0)));
}

TEST_CASE("one Gaussian gives K = 1 and gap 0", "[switch]") {
  Normal normal(11);
  const std::vector<double> x = gaussian(normal, 500, 2.0, 1.5);
  const sw::MixtureSelection selection = sw::select_mixture(x, 5, {});
  CHECK(selection.k == 1);
  CHECK(sw::smallest_mean_gap(selection.mixture) == 0.0);
  CHECK(selection.mixture.means[0] == Approx(2.0).margin(0.2));
  CHECK(selection.mixture.variances[0] == Approx(2.25).margin(0.3));
}

TEST_CASE("three modes: K = 3 and the gap is the smaller distance", "[switch]") {
  Normal normal(5);
  std::vector<double> x = gaussian(normal, 200, -4.0, 0.3);
  for (double v : gaussian(normal, 200, 0.0, 0.3)) x.push_back(v);
  for (double v : gaussian(normal, 200, 2.0, 0.3)) x.push_back(v);
  const sw::MixtureSelection selection = sw::select_mixture(x, 5, {});
  CHECK(selection.k == 3);
  CHECK(sw::smallest_mean_gap(selection.mixture) == Approx(2.0).margin(0.1));
}

TEST_CASE("degenerate samples give K = 1 without an exception", "[switch]") {
  CHECK(sw::select_mixture({}, 3, {}).k == 1);
  CHECK(sw::select_mixture({1.5}, 3, {}).k == 1);
  const sw::MixtureSelection same = sw::select_mixture({2.0, 2.0, 2.0, 2.0}, 3, {});
  CHECK(same.k == 1);
  CHECK(same.mixture.means[0] == 2.0);
  CHECK(same.mixture.variances[0] > 0.0);
  CHECK(std::isfinite(same.mixture.log_likelihood));
  CHECK(sw::smallest_mean_gap(same.mixture) == 0.0);
  // Two distinct values: k = 3 is skipped (bic +infinity).
  const sw::MixtureSelection two = sw::select_mixture({0.0, 0.0, 1.0, 1.0}, 3, {});
  CHECK(std::isinf(two.bic[2]));
  CHECK(std::isfinite(two.bic[0]));
  // fit_gaussian_mixture asked for more components on constant data returns one.
  CHECK(sw::fit_gaussian_mixture({3.0, 3.0, 3.0}, 2, {}).components() == 1);
}

TEST_CASE("NaN or Inf samples and invalid arguments throw hcp::Error", "[switch]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  CHECK_THROWS_AS(sw::select_mixture({1.0, nan, 2.0}, 3, {}), hcp::Error);
  CHECK_THROWS_AS(sw::fit_gaussian_mixture({1.0, inf}, 1, {}), hcp::Error);
  CHECK_THROWS_AS(sw::select_mixture({1.0, 2.0}, 0, {}), hcp::Error);
  CHECK_THROWS_AS(sw::scott_bandwidth({1.0, nan}), hcp::Error);
  CHECK_THROWS_AS(sw::scott_bandwidth({}), hcp::Error);
  CHECK_THROWS_AS(sw::kde_on_grid({0.0}, {0.0, 1.0}, 0.0), hcp::Error);
  CHECK_THROWS_AS(sw::first_principal_component({{1.0, nan}, {2.0, 3.0}}), hcp::Error);
  CHECK_THROWS_AS(sw::first_principal_component({{1.0, 2.0}, {3.0}}), hcp::Error);
  CHECK_THROWS_AS(sw::moving_average({1.0}, 0), hcp::Error);
  CHECK_THROWS_AS(sw::switch_curves({{1.0, nan}}, {0}, {0.5}, 3, 1, 16, {}), hcp::Error);
  CHECK_THROWS_AS(sw::switch_curves({{1.0}, {2.0}}, {0, 1}, {0.5, 0.6}, 3, 1, 16, {}),
                  hcp::Error);  // t ascending: not sampling order
}

TEST_CASE("Scott's bandwidth is n^(-1/5) times the sample standard deviation", "[switch]") {
  // x = 1..5: mean 3, sum of squares 10, std (n - 1) = sqrt(2.5); 5^(-1/5) * sqrt(2.5).
  CHECK(sw::scott_bandwidth({1.0, 2.0, 3.0, 4.0, 5.0}) == Approx(1.145977269496164).epsilon(1e-12));
  CHECK(sw::scott_bandwidth({4.0, 4.0, 4.0}) > 0.0);
  CHECK(sw::scott_bandwidth({4.0, 4.0, 4.0}) < 1e-9);
  CHECK(sw::scott_bandwidth({7.0}) > 0.0);
}

TEST_CASE("the KDE of one point is a Gaussian bump peaked at 1 at the point", "[switch]") {
  std::vector<double> grid;
  for (int i = 0; i <= 80; ++i) grid.push_back(-2.0 + 0.05 * i);  // grid[40] = 0, grid[50] = 0.5
  const std::vector<double> p = sw::kde_on_grid({0.0}, grid, 0.5);
  REQUIRE(p.size() == grid.size());
  CHECK(p[40] == Approx(1.0));
  CHECK(p[50] == Approx(std::exp(-0.5)));
  CHECK(p[30] == Approx(std::exp(-0.5)));
  CHECK(p[60] == Approx(std::exp(-2.0)));
  for (double v : p) CHECK(v <= 1.0);
}

TEST_CASE("the density change is 0 for identical samples and positive for shifted ones",
          "[switch]") {
  Normal normal(3);
  const std::vector<double> a = gaussian(normal, 200, 0.0, 1.0);
  std::vector<double> b = a;
  for (double& v : b) v += 1.0;
  const std::vector<double> grid = sw::evaluation_grid({a, a, b}, 512);
  REQUIRE(grid.size() == 512);
  const double h = sw::scott_bandwidth(a);
  const std::vector<double> pa = sw::kde_on_grid(a, grid, h);
  CHECK(sw::density_change(pa, sw::kde_on_grid(a, grid, h), grid) == 0.0);
  CHECK(sw::density_change(pa, sw::kde_on_grid(b, grid, h), grid) > 0.5);
  // Trapezoid of |p - p_prev| by hand: |0 - 1| at x = 0, |2 - 1| at x = 1, |1 - 1| at x = 3.
  CHECK(sw::density_change({1.0, 1.0, 1.0}, {0.0, 2.0, 1.0}, {0.0, 1.0, 3.0}) ==
        Approx(0.5 * 2.0 + 0.5 * 1.0 * 2.0));
}

TEST_CASE("the evaluation grid spans all steps padded by 3 widest bandwidths", "[switch]") {
  const std::vector<double> narrow = {0.0, 0.1, 0.2};
  const std::vector<double> wide = {-5.0, 0.0, 5.0};
  const double pad = 3.0 * sw::scott_bandwidth(wide);
  const std::vector<double> grid = sw::evaluation_grid({narrow, wide}, 11);
  REQUIRE(grid.size() == 11);
  CHECK(grid.front() == Approx(-5.0 - pad));
  CHECK(grid.back() == Approx(5.0 + pad));
  CHECK(grid[5] == Approx(0.0).margin(1e-12));
}

TEST_CASE("the first principal component of points along a line recovers the line", "[switch]") {
  Normal normal(19);
  const std::vector<double> u = {1.0 / 3.0, 2.0 / 3.0, -2.0 / 3.0};
  const std::vector<double> centre = {1.0, -2.0, 0.5};
  std::vector<std::vector<double>> rows;
  for (int i = 0; i < 100; ++i) {
    const double s = 3.0 * normal();
    std::vector<double> row(3);
    for (size_t j = 0; j < 3; ++j) row[j] = centre[j] + s * u[j] + 1e-3 * normal();
    rows.push_back(row);
  }
  const sw::Projection projection = sw::first_principal_component(rows);
  // The sign: the largest-magnitude component positive (the first of the tied +-2/3 is +).
  for (size_t j = 0; j < 3; ++j) CHECK(projection.direction[j] == Approx(u[j]).margin(1e-3));
  for (size_t j = 0; j < 3; ++j) CHECK(projection.mean[j] == Approx(centre[j]).margin(0.5));
  // The projection of centre + 2u is 2 (up to the mean's offset along u).
  std::vector<double> row(3);
  for (size_t j = 0; j < 3; ++j) row[j] = projection.mean[j] + 2.0 * u[j];
  CHECK(sw::project(projection, row) == Approx(2.0).margin(1e-3));
  const std::vector<float> row_f(row.begin(), row.end());
  CHECK(sw::project(projection, row_f.data(), row_f.size()) == Approx(2.0).margin(1e-3));
  CHECK_THROWS_AS(sw::project(projection, row_f.data(), 2), hcp::Error);

  // Zero variance: e_0, every projection 0.
  const sw::Projection flat = sw::first_principal_component({{1.0, 2.0}, {1.0, 2.0}});
  CHECK(flat.direction == std::vector<double>{1.0, 0.0});
  CHECK(sw::project(flat, std::vector<double>{1.0, 2.0}) == 0.0);
}

TEST_CASE("the moving average is trailing in sampling order", "[switch]") {
  const std::vector<double> v = {1.0, 2.0, 3.0, 4.0, 8.0};
  CHECK(sw::moving_average(v, 1) == v);
  const std::vector<double> m2 = sw::moving_average(v, 2);
  const std::vector<double> e2 = {1.0, 1.5, 2.5, 3.5, 6.0};
  REQUIRE(m2.size() == e2.size());
  for (size_t i = 0; i < e2.size(); ++i) CHECK(m2[i] == Approx(e2[i]));
  const std::vector<double> m3 = sw::moving_average(v, 3);
  CHECK(m3[1] == Approx(1.5));
  CHECK(m3[4] == Approx(5.0));
  const std::vector<double> m9 = sw::moving_average(v, 9);  // longer than v: running means
  CHECK(m9[4] == Approx(3.6));
  CHECK(sw::moving_average({}, 3).empty());
}

TEST_CASE("the rule picks the earliest step meeting all three criteria", "[switch]") {
  sw::SwitchCurves curves;
  curves.t = {9, 8, 7, 6, 5, 4};
  // Per step t = 9, 8, 7, 6, 5, 4:
  curves.gap_smoothed = {0.0, 0.3, 0.3, 0.3, 0.3, 0.3};
  curves.noise_share = {1.0, 0.4, 0.9, 0.3, 0.2, 0.1};
  curves.change = {0.0, 0.2, 1.0, 0.9, 0.8, 0.1};
  curves.gap = curves.gap_smoothed;
  curves.k = {1, 2, 2, 2, 2, 2};
  sw::SwitchRule rule;
  rule.tau = 0.1;
  rule.eta = 0.5;
  rule.gamma = 0.25;  // c >= 0.75
  // t = 8 meets gap and noise only; t = 7 gap and change only; t = 6 and t = 5 all three.
  const sw::SwitchDecision decision = sw::apply_switch_rule(curves, rule);
  CHECK(decision.found);
  CHECK(decision.index == 3);
  CHECK(decision.t == 6);
  CHECK_FALSE(decision.reason.empty());

  rule.gamma = 0.05;  // c >= 0.95: only t = 7, where the noise share is too large
  const sw::SwitchDecision none = sw::apply_switch_rule(curves, rule);
  CHECK_FALSE(none.found);
  CHECK(none.t == -1);
  CHECK(none.reason.find("1 - alphas_cumprod <= 0.5 while c >=") != std::string::npos);

  rule.gamma = 0.25;
  rule.tau = 1.0;  // no step has the gap
  const sw::SwitchDecision no_gap = sw::apply_switch_rule(curves, rule);
  CHECK_FALSE(no_gap.found);
  CHECK(no_gap.reason.find("no step has gap >= 1") != std::string::npos);

  CHECK_FALSE(sw::apply_switch_rule(sw::SwitchCurves{}, rule).found);
  curves.change.pop_back();
  CHECK_THROWS_AS(sw::apply_switch_rule(curves, rule), hcp::Error);
}

TEST_CASE("switch_curves on a synthetic chain: noise at first, two modes at the end", "[switch]") {
  const Chain chain = synthetic_chain(30, 200, 23);
  const sw::SwitchCurves curves =
      sw::switch_curves(chain.features, chain.t, chain.alphas_cumprod, 3, 3, 256, {});
  REQUIRE(curves.t.size() == 30);
  REQUIRE(curves.k.size() == 30);
  REQUIRE(curves.gap_smoothed.size() == 30);
  REQUIRE(curves.change.size() == 30);
  CHECK(curves.t.front() == 29);
  CHECK(curves.t.back() == 0);
  CHECK(curves.k.front() == 1);
  CHECK(curves.k.back() == 2);
  CHECK(curves.gap.back() == Approx(2.0).margin(0.2));
  CHECK(curves.change.front() == 0.0);
  for (size_t s = 1; s < curves.change.size(); ++s) CHECK(curves.change[s] > 0.0);
  CHECK(curves.noise_share.front() == Approx(1.0 - chain.alphas_cumprod.front()));
  CHECK(curves.gap_smoothed == sw::moving_average(curves.gap, 3));

  sw::SwitchRule rule;
  rule.tau = 0.5;
  rule.eta = 0.9;
  rule.gamma = 1.0;  // the change criterion always holds
  const sw::SwitchDecision decision = sw::apply_switch_rule(curves, rule);
  REQUIRE(decision.found);
  CHECK(curves.gap_smoothed[decision.index] >= 0.5);
  CHECK(curves.noise_share[decision.index] <= 0.9);
  for (size_t s = 0; s < decision.index; ++s) {
    CHECK((curves.gap_smoothed[s] < 0.5 || curves.noise_share[s] > 0.9));
  }
}

TEST_CASE("the same input gives an identical result", "[switch]") {
  const Chain chain = synthetic_chain(12, 150, 29);
  const sw::SwitchCurves a =
      sw::switch_curves(chain.features, chain.t, chain.alphas_cumprod, 3, 3, 128, {});
  const sw::SwitchCurves b =
      sw::switch_curves(chain.features, chain.t, chain.alphas_cumprod, 3, 3, 128, {});
  CHECK(a.k == b.k);
  CHECK(a.gap == b.gap);
  CHECK(a.gap_smoothed == b.gap_smoothed);
  CHECK(a.noise_share == b.noise_share);
  CHECK(a.change == b.change);
  const std::vector<double> x = two_gaussians(31, 200, -1.0, 1.5, 0.4);
  const sw::MixtureSelection s1 = sw::select_mixture(x, 4, {});
  const sw::MixtureSelection s2 = sw::select_mixture(x, 4, {});
  CHECK(s1.k == s2.k);
  CHECK(s1.mixture.means == s2.mixture.means);
  CHECK(s1.mixture.variances == s2.mixture.variances);
  CHECK(s1.mixture.weights == s2.mixture.weights);
  CHECK(s1.bic == s2.bic);
}

TEST_CASE("seed 0 of the selection is switch.seed itself, the others derive from it", "[switch]") {
  CHECK(sw::selection_seed(7, 0) == 7);  // switch.seeds: 1 draws the chains of before
  CHECK(sw::selection_seed(0, 0) == 0);
  CHECK(sw::selection_seed(7, 1) == hcp::derive_seed(7, "switch.seed.1"));
  CHECK(sw::selection_seed(7, 2) == hcp::derive_seed(7, "switch.seed.2"));
  CHECK(sw::selection_seed(7, 1) != 7);
  CHECK(sw::selection_seed(7, 1) != sw::selection_seed(7, 2));
  CHECK(sw::selection_seed(7, 1) != sw::selection_seed(8, 1));
  CHECK_THROWS_AS(sw::selection_seed(7, -1), hcp::Error);
}

TEST_CASE("the median N_s over seeds is the middle one, the lower middle one for an even count",
          "[switch]") {
  const sw::PrefixSpread odd = sw::prefix_spread({51, 47, 50});
  CHECK(odd.median == 50);
  CHECK(odd.median_index == 2);
  CHECK(odd.min == 47);
  CHECK(odd.max == 51);

  const sw::PrefixSpread even = sw::prefix_spread({47, 51, 50, 44});  // sorted 44 47 50 51
  CHECK(even.median == 47);
  CHECK(even.median_index == 0);
  CHECK(even.min == 44);
  CHECK(even.max == 51);

  const sw::PrefixSpread two = sw::prefix_spread({50, 47});
  CHECK(two.median == 47);
  CHECK(two.median_index == 1);

  const sw::PrefixSpread ties = sw::prefix_spread({30, 25, 47, 25, 25});  // the first seed with 25
  CHECK(ties.median == 25);
  CHECK(ties.median_index == 1);

  const sw::PrefixSpread one = sw::prefix_spread({12});
  CHECK(one.median == 12);
  CHECK(one.median_index == 0);
  CHECK(one.min == 12);
  CHECK(one.max == 12);

  CHECK_THROWS_AS(sw::prefix_spread({}), hcp::Error);
}
