#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "envs/pusht/pusht_geometry.h"
#include "envs/pusht/pusht_modes.h"
#include "hcp/core/error.h"

namespace pt = hcp::envs::pusht;

namespace {

constexpr double kModesPi = 3.14159265358979323846;

// Block at (256, 256, 0): its centre of mass is at (256, 301).
constexpr float kBx = 256, kBy = 256;
constexpr double kCx = 256, kCy = 301;

hcp::task::Observation obs_at(double ax, double ay, float bx = kBx, float by = kBy, float angle = 0) {
  return {{"state", {{5}, {static_cast<float>(ax), static_cast<float>(ay), bx, by, angle}}}};
}

// The agent on a circle of radius 150 around the centre of mass, from angle a0 to a1 (rad,
// screen convention: y down), in `n` steps, the block untouched.
std::vector<hcp::task::Observation> arc(double a0, double a1, int n) {
  std::vector<hcp::task::Observation> out;
  for (int k = 0; k <= n; ++k) {
    const double a = a0 + (a1 - a0) * k / n;
    out.push_back(obs_at(kCx + 150 * std::cos(a), kCy + 150 * std::sin(a)));
  }
  return out;
}

}  // namespace

TEST_CASE("pusht labeller: going around the block clockwise on the screen is mode 0", "[pusht]") {
  const pt::PushTModeLabeller labeller;
  CHECK(labeller.num_modes() == 2);
  // right -> bottom -> left (y down: clockwise as seen on the screen), then the block moves
  auto obs = arc(0, kModesPi, 20);
  obs.push_back(obs_at(kCx - 140, kCy, kBx + 3, kBy));
  const hcp::task::ModeLabel cw = labeller.label(obs);
  CHECK(cw.mode == 0);
  CHECK(cw.name == "cw");
  CHECK(cw.choices == std::vector<int>{0});
  // the mirror image: right -> top -> left
  auto ccw = arc(0, -kModesPi, 20);
  ccw.push_back(obs_at(kCx - 140, kCy, kBx + 3, kBy));
  CHECK(labeller.label(ccw).mode == 1);
  CHECK(labeller.label(ccw).name == "ccw");
}

TEST_CASE("pusht labeller: only the approach before the first push counts", "[pusht]") {
  const pt::PushTModeLabeller labeller;
  // a short counter-clockwise approach, a push (the block turns), then a long clockwise loop
  auto obs = arc(0, -0.4, 4);
  obs.push_back(obs_at(kCx + 140 * std::cos(-0.4), kCy + 140 * std::sin(-0.4), kBx, kBy, 0.05f));
  for (const auto& o : arc(0, 1.9 * kModesPi, 30)) {
    auto moved = o;
    moved["state"].data[4] = 0.05f;
    obs.push_back(moved);
  }
  const pt::ApproachSweep sweep = pt::approach_sweep([&] {
    std::vector<std::vector<float>> s;
    for (const auto& o : obs) s.push_back(o.at("state").data);
    return s;
  }());
  CHECK(sweep.first_push == 5);
  CHECK(labeller.label(obs).mode == 1);
  // small moves of the block (under 0.5 px and 0.01 rad) are not a push
  auto still = arc(0, 1.0, 10);
  for (auto& o : still) o["state"].data[2] += 0.2f;
  CHECK(pt::approach_sweep([&] {
          std::vector<std::vector<float>> s;
          for (const auto& o : still) s.push_back(o.at("state").data);
          return s;
        }()).angle == Approx(1.0).margin(0.01));
}

TEST_CASE("pusht labeller: a block that never moves uses the whole episode", "[pusht]") {
  const pt::PushTModeLabeller labeller;
  CHECK(labeller.label(arc(2.0, 3.5, 15)).mode == 0);
  CHECK(labeller.label(arc(2.0, 0.5, 15)).mode == 1);
  // crossing the +-pi seam of atan2 is handled by wrapping each increment
  CHECK(labeller.label(arc(kModesPi - 0.3, kModesPi + 0.3, 6)).mode == 0);
}

TEST_CASE("pusht labeller: no sweep is no mode, a malformed observation throws", "[pusht]") {
  const pt::PushTModeLabeller labeller;
  std::vector<hcp::task::Observation> still(5, obs_at(100, 100));
  CHECK(labeller.label(still).mode == -1);
  CHECK(labeller.label(still).name == "none");
  CHECK(labeller.label({}).mode == -1);
  // moving straight towards the centre of mass sweeps nothing
  CHECK(labeller.label({obs_at(kCx + 200, kCy), obs_at(kCx + 150, kCy), obs_at(kCx + 100, kCy)}).mode == -1);
  std::vector<hcp::task::Observation> bad{obs_at(1, 2), {{"state", {{4}, {1, 2, 3, 4}}}}};
  CHECK_THROWS_WITH(labeller.label(bad), Catch::Contains("observation 1"));
}
