#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>

#include "envs/pusht/pusht_env.h"
#include "envs/pusht/pusht_geometry.h"
#include "envs/pusht/pusht_state_obs.h"
#include "hcp/core/digest.h"
#include "hcp/core/error.h"

namespace pt = hcp::envs::pusht;
using pt::Pose2;
using pt::PushTEnv;
using pt::PushTSettings;

namespace {

constexpr double kEnvPi = 3.14159265358979323846;

hcp::task::Observation state(float ax, float ay, float bx, float by, float angle) {
  return {{"state", {{5}, {ax, ay, bx, by, angle}}}};
}

PushTSettings settings_with(const std::string& obs) {
  PushTSettings s;
  s.obs = obs;
  return s;
}

// The pose `delta` expressed in the frame of `base` (base composed with delta).
Pose2 compose(const Pose2& base, const Pose2& delta) {
  const hcp::task::Point2 p = pt::to_world(base, {delta.x, delta.y});
  return {p.x, p.y, base.angle + delta.angle};
}

// FNV-1a over every observation value and reward of an episode driven by a fixed action stream.
std::uint64_t hash_episode(PushTEnv& env, std::uint64_t seed, int steps) {
  hcp::Digest h;
  auto mix = [&](const void* p, size_t n) { h.add_bytes(p, n); };
  hcp::task::Observation obs = env.reset(seed);
  std::mt19937_64 actions(7);
  for (int k = 0; k < steps; ++k) {
    for (const auto& [key, a] : obs) mix(a.data.data(), a.data.size() * sizeof(float));
    // a target that wanders around the block, so that the run includes pushes
    const auto& s = obs.at("state").data;
    const float tx = s[2] + static_cast<float>(actions() % 161) - 80.0f;
    const float ty = s[3] + static_cast<float>(actions() % 161) - 40.0f;
    const hcp::task::StepResult r = env.step({tx, ty});
    mix(&r.reward, sizeof r.reward);
    obs = r.obs;
    if (r.done) break;
  }
  return h.value();
}

}  // namespace

TEST_CASE("pusht geometry: the T's area, centre of mass and inertia are DP's", "[pusht]") {
  CHECK(pt::tee_area() == Approx(6300.0));
  double parts = 0;
  for (const auto& part : pt::tee_parts_local()) parts += std::abs(pt::signed_area(part));
  CHECK(parts == Approx(6300.0));
  CHECK(std::abs(pt::signed_area(pt::tee_outline_local())) == Approx(6300.0));
  CHECK(pt::tee_centre_of_mass().y == Approx(45.0));
  CHECK(pt::tee_inertia() == Approx(2550.0));
}

TEST_CASE("pusht geometry: convex clipping of squares gives the hand-computed overlap", "[pusht]") {
  const pt::Polygon a{{0, 0}, {10, 0}, {10, 10}, {0, 10}};
  const pt::Polygon b{{5, 5}, {5, 15}, {15, 15}, {15, 5}};  // clockwise on purpose
  CHECK(std::abs(pt::signed_area(pt::clip_convex(a, b))) == Approx(25.0));
  const pt::Polygon far{{20, 20}, {30, 20}, {30, 30}, {20, 30}};
  CHECK(pt::clip_convex(a, far).empty());
  // a diamond inside the square: the intersection is the diamond
  const pt::Polygon diamond{{5, 1}, {9, 5}, {5, 9}, {1, 5}};
  CHECK(std::abs(pt::signed_area(pt::clip_convex(a, diamond))) == Approx(32.0));
}

TEST_CASE("pusht coverage: 1 at the goal, hand-computed areas for shifted and rotated poses",
          "[pusht]") {
  const Pose2 goal = pt::goal_pose();
  CHECK(goal.x == 256.0);
  CHECK(goal.y == 256.0);
  CHECK(goal.angle == Approx(kEnvPi / 4));
  CHECK(pt::coverage(goal, goal) == Approx(1.0).epsilon(1e-12));
  // 10 px along the block's own x: bars overlap 110 x 30, stems 20 x 90 -> 5100 / 6300
  CHECK(pt::coverage(compose(goal, {10, 0, 0}), goal) == Approx(5100.0 / 6300.0).epsilon(1e-9));
  // 10 px along its y: bars 120 x 20, stems 30 x 80, the goal's stem meets the moved bar 30 x 10
  CHECK(pt::coverage(compose(goal, {0, 10, 0}), goal) == Approx(5100.0 / 6300.0).epsilon(1e-9));
  // a quarter turn about the local origin: 900 + 450 + 450 = 1800
  CHECK(pt::coverage(compose(goal, {0, 0, kEnvPi / 2}), goal) ==
        Approx(1800.0 / 6300.0).epsilon(1e-9));
  // a half turn: the two Ts only touch along y = 0
  CHECK(pt::coverage(compose(goal, {0, 0, kEnvPi}), goal) == Approx(0.0).margin(1e-9));
  // far away
  CHECK(pt::coverage({100, 400, 0.3}, goal) == 0.0);
  // symmetric in its arguments
  const Pose2 p{250, 262, 0.7};
  CHECK(pt::tee_overlap_area(p, goal) == Approx(pt::tee_overlap_area(goal, p)));
}

TEST_CASE("pusht: angles wrap to [0, 2 pi) and (-pi, pi]", "[pusht]") {
  CHECK(pt::wrap_angle_positive(-0.5) == Approx(2 * kEnvPi - 0.5));
  CHECK(pt::wrap_angle_positive(7.0) == Approx(7.0 - 2 * kEnvPi));
  CHECK(pt::wrap_angle(3 * kEnvPi / 2) == Approx(-kEnvPi / 2));
  const Pose2 pose{100, 200, 0.9};
  const hcp::task::Point2 w = pt::to_world(pose, {30, -12});
  const hcp::task::Point2 back = pt::to_local(pose, w);
  CHECK(back.x == Approx(30.0));
  CHECK(back.y == Approx(-12.0));
}

TEST_CASE("pusht: the PD controller brings the agent to a fixed target and keeps it there",
          "[pusht]") {
  PushTEnv env(settings_with("state"));
  env.reset_to(0, state(100, 100, 400, 400, 0));
  double overshoot = 0;
  for (int k = 0; k < 30; ++k) {
    env.step({200, 150});
    overshoot = std::max(overshoot, env.state().agent.x - 200.0);
  }
  const pt::SimState s = env.state();
  CHECK(s.agent.x == Approx(200.0).margin(0.05));
  CHECK(s.agent.y == Approx(150.0).margin(0.05));
  CHECK(std::hypot(s.agent_velocity.x, s.agent_velocity.y) < 1.0);
  CHECK(overshoot < 0.5);  // k_p 100, k_v 20: critically damped
  // after one control step from rest the agent has covered 1 - 2/e of the way (26%) up to the
  // discretisation of the 100 Hz Euler steps
  env.reset_to(0, state(100, 100, 400, 400, 0));
  env.step({200, 100});
  CHECK(env.state().agent.x - 100.0 == Approx(100 * (1 - 2 * std::exp(-1.0))).margin(5.0));
}

TEST_CASE("pusht: a push moves the block along the contact normal, no push leaves it still",
          "[pusht]") {
  PushTEnv env(settings_with("state"));
  // a push up the centre line (x = 256 runs through the centre of mass): pure translation
  env.reset_to(0, state(256, 450, 256, 300, 0));
  for (int k = 0; k < 20; ++k) env.step({256, 250});
  pt::SimState s = env.state();
  CHECK(s.block.x == Approx(256.0).margin(0.01));
  CHECK(s.block.angle == Approx(0.0).margin(1e-4));
  // the agent stops at 250: the block's bottom edge (local y = 120) rests on its circle
  CHECK(s.block.y + 120.0 == Approx(250.0 - pt::kAgentRadius).margin(0.5));

  // off the centre line the same push also turns the block
  env.reset_to(0, state(296, 450, 256, 300, 0));
  for (int k = 0; k < 20; ++k) env.step({296, 300});
  CHECK(std::abs(pt::wrap_angle(env.state().block.angle)) > 0.05);

  // moving away from the block: it keeps its pose exactly
  env.reset_to(0, state(100, 450, 256, 300, 0.3f));
  for (int k = 0; k < 20; ++k) env.step({50, 480});
  s = env.state();
  CHECK(s.block.x == Approx(256.0).margin(1e-4));
  CHECK(s.block.y == Approx(300.0).margin(1e-4));
  CHECK(s.block.angle == Approx(0.3).margin(1e-5));
}

TEST_CASE("pusht: the block at the goal succeeds at once with reward 1", "[pusht]") {
  PushTEnv env(settings_with("state"));
  const Pose2 g = pt::goal_pose();
  env.reset_to(0, state(60, 60, static_cast<float>(g.x), static_cast<float>(g.y),
                        static_cast<float>(g.angle)));
  const hcp::task::StepResult r = env.step({60, 60});
  CHECK(r.success);
  CHECK(r.done);
  CHECK(r.reward == Approx(1.0));
  CHECK(r.info.at("coverage") > 0.999);
  CHECK_THROWS_AS(env.step({60, 60}), hcp::Error);
}

TEST_CASE("pusht: an episode ends at max_steps with a timeout", "[pusht]") {
  PushTSettings s = settings_with("state");
  s.max_steps = 5;
  PushTEnv env(s);
  env.reset(3);
  hcp::task::StepResult r;
  for (int k = 0; k < 5; ++k) {
    REQUIRE_FALSE(r.done);
    r = env.step({50, 50});
  }
  CHECK(r.done);
  CHECK_FALSE(r.success);
  CHECK(r.info.at("timeout") == 1.0);
  CHECK(r.reward == Approx(std::min(1.0, r.info.at("coverage") / 0.95)));
}

TEST_CASE("pusht: the same seed and actions give the identical trajectory", "[pusht]") {
  PushTEnv a(settings_with("all"));
  PushTEnv b(settings_with("all"));
  const std::uint64_t ha = hash_episode(a, 11, 120);
  CHECK(ha == hash_episode(b, 11, 120));
  CHECK(ha == hash_episode(a, 11, 120));  // reset clears everything of the previous episode
  CHECK(ha != hash_episode(a, 12, 120));
}

TEST_CASE("pusht: resets follow DP's distribution", "[pusht]") {
  PushTEnv env(settings_with("state"));
  bool angles_spread = false;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    const auto s = env.reset(seed).at("state").data;
    CHECK(s[0] >= 50);
    CHECK(s[0] <= 450);
    CHECK(s[0] == std::round(s[0]));  // integers (the agent is at rest)
    CHECK(s[1] == std::round(s[1]));
    REQUIRE(s.size() == 6);
    CHECK(s[4] * s[4] + s[5] * s[5] == Approx(1.0).margin(1e-6));  // cos, sin of the angle
    const double angle = pt::wrap_angle_positive(std::atan2(s[5], s[4]));
    if (angle > 5.5) angles_spread = true;
    // the block is drawn in [100, 400]; only an agent drawn inside it moves it in the first step
    CHECK(s[2] > 40);
    CHECK(s[2] < 460);
  }
  CHECK(angles_spread);
  CHECK(pt::draw_initial_state(5).block.x == pt::draw_initial_state(5).block.x);
}

TEST_CASE("pusht: state holds the angle as cos, sin; 6 and DP's 5 values both reset", "[pusht]") {
  PushTEnv env(settings_with("state"));
  // An agent far from the block: the reset's physics step leaves the block where it is.
  for (const float angle : {0.1f, 3.0f, 6.2f, -2.5f}) {
    INFO("angle " << angle);
    const auto six = pt::state_obs_values({60, 60}, {300, 300, angle});
    REQUIRE(six.size() == 6);
    CHECK(six[4] == Approx(std::cos(angle)));
    CHECK(six[5] == Approx(std::sin(angle)));
    const auto a = env.reset_to(0, {{"state", {{6}, six}}}).value().at("state").data;
    const auto b = env.reset_to(0, state(60, 60, 300, 300, angle)).value().at("state").data;
    for (size_t k = 0; k < 6; ++k) CHECK(a[k] == Approx(b[k]).margin(1e-6));
    CHECK(a[4] == Approx(std::cos(angle)).margin(1e-6));
    CHECK(a[5] == Approx(std::sin(angle)).margin(1e-6));
  }
  // No jump at the wrap: states either side of angle 0 are close.
  const auto below = pt::state_obs_values({60, 60}, {300, 300, -1e-3});
  const auto above = pt::state_obs_values({60, 60}, {300, 300, 2 * kEnvPi - 2e-3});
  CHECK(std::abs(below[4] - above[4]) < 1e-5);
  CHECK(std::abs(below[5] - above[5]) < 2e-3);
  CHECK_THROWS_WITH(pt::read_state_obs({1, 2, 3, 4}, "here"),
                    Catch::StartsWith("here: 'state' has 4 values, expected 6"));
}

TEST_CASE("pusht: observation keys and shapes for every obs type", "[pusht]") {
  struct Case {
    std::string obs;
    std::vector<std::string> keys;
  };
  const std::vector<Case> cases{{"state", {"state"}},
                                {"keypoints", {"keypoints", "state"}},
#ifdef HCP_WITH_OPENCV
                                {"image", {"agent_pos", "image", "state"}},
                                {"all", {"agent_pos", "image", "keypoints", "state"}}
#endif
  };
  for (const Case& c : cases) {
    PushTEnv env(settings_with(c.obs));
    const hcp::task::Observation obs = env.reset(1);
    std::vector<std::string> keys;
    for (const auto& [k, v] : obs) keys.push_back(k);
    CHECK(keys == c.keys);
    const auto spec = env.observation_spec();
    REQUIRE(spec.size() == c.keys.size());
    for (const auto& sp : spec) {
      const auto& a = obs.at(sp.name);
      CHECK(a.shape == sp.shape);
      std::int64_t n = 1;
      for (auto d : a.shape) n *= d;
      CHECK(static_cast<std::int64_t>(a.data.size()) == n);
    }
  }
  PushTEnv env(settings_with("keypoints"));
  const hcp::task::Observation obs = env.reset(4);
  const auto& s = obs.at("state").data;
  const auto& kp = obs.at("keypoints").data;
  CHECK(obs.at("keypoints").shape == std::vector<std::int64_t>{20});
  CHECK(obs.at("state").shape == std::vector<std::int64_t>{6});
  // DP's 9 keypoints placed by the block pose; the last two values are the agent
  const pt::StateObs st = pt::read_state_obs(s, "test");
  for (size_t j = 0; j < 9; ++j) {
    const hcp::task::Point2 p = pt::to_world(st.block, pt::keypoints_local()[j]);
    CHECK(kp[2 * j] == Approx(p.x).margin(1e-3));
    CHECK(kp[2 * j + 1] == Approx(p.y).margin(1e-3));
  }
  CHECK(kp[18] == s[0]);
  CHECK(kp[19] == s[1]);
  CHECK(env.action_spec().shape == std::vector<std::int64_t>{2});
  CHECK(env.idle_action(obs) == std::vector<float>{s[0], s[1]});
}

#ifdef HCP_WITH_OPENCV
TEST_CASE("pusht: the image observation shows the agent, the block and the goal", "[pusht]") {
  PushTSettings st = settings_with("image");
  PushTEnv env(st);
  // agent at (100, 100) (pixel ~ (18.75, 18.75) at 96 px), block far from the goal
  const hcp::task::Observation obs = env.reset_to(0, state(100, 100, 400, 80, 0)).value();
  const auto& img = obs.at("image");
  REQUIRE(img.shape == std::vector<std::int64_t>{3, 96, 96});
  const auto px = [&](int ch, double wx, double wy) {
    const int x = static_cast<int>(wx * 96 / 512), y = static_cast<int>(wy * 96 / 512);
    return img.data[static_cast<size_t>((ch * 96 + y) * 96 + x)];
  };
  // agent: royal blue (65, 105, 225)
  CHECK(px(0, 100, 100) == Approx(65 / 255.0).margin(0.02));
  CHECK(px(2, 100, 100) == Approx(225 / 255.0).margin(0.02));
  // the goal's centre of mass: light green (144, 238, 144)
  const hcp::task::Point2 g = pt::to_world(pt::goal_pose(), pt::tee_centre_of_mass());
  CHECK(px(1, g.x, g.y) == Approx(238 / 255.0).margin(0.02));
  // the block's bar: light slate grey (119, 136, 153)
  CHECK(px(0, 400, 95) == Approx(119 / 255.0).margin(0.02));
  // an empty corner: white
  CHECK(px(1, 480, 480) == Approx(1.0).margin(0.01));
  for (float v : img.data) {
    REQUIRE(v >= 0.0f);
    REQUIRE(v <= 1.0f);
  }
  const hcp::task::Image big = env.render();
  CHECK(big.width == 512);
  CHECK(big.rgb.size() == 512u * 512u * 3u);
  CHECK(env.render_paths({{{10, 10}, {200, 300}}}, {0}, 300).width == 300);
  CHECK_THROWS_AS(env.render_paths({{{10, 10}}}, {0, 1}, 300), hcp::Error);
}
#endif

TEST_CASE("pusht: bad input is one clear error", "[pusht]") {
  PushTSettings s;
  s.sim_hz = 95;
  CHECK_THROWS_WITH(PushTEnv(s), Catch::Contains("multiple of control_hz"));
  PushTEnv env(settings_with("state"));
  CHECK_THROWS_WITH(env.step({1, 2}), Catch::Contains("before reset"));
  env.reset(0);
  CHECK_THROWS_WITH(env.step({1}), Catch::Contains("2 values"));
  CHECK_THROWS_WITH(env.step({NAN, 2}), Catch::Contains("not finite"));
  CHECK_THROWS_WITH(env.reset_to(0, {{"state", {{4}, {1, 2, 3, 4}}}}), Catch::Contains("5"));
  CHECK_THROWS_WITH(env.reset_to(0, {}), Catch::Contains("no 'state'"));
}
