#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>

#include "envs/avoiding/avoiding_env.h"
#include "envs/avoiding/avoiding_geometry.h"
#include "hcp/core/digest.h"
#include "hcp/core/error.h"

using hcp::envs::avoiding::AvoidingEnv;
using hcp::envs::avoiding::AvoidingSettings;
namespace av = hcp::envs::avoiding;

namespace {

hcp::task::Observation state(float dx, float dy, float cx, float cy) {
  return {{"state", {{4}, {dx, dy, cx, cy}}}};
}

// FNV-1a over the bytes of every observation value and reward of an episode.
std::uint64_t hash_episode(AvoidingEnv& env, std::uint64_t seed, int steps) {
  hcp::Digest h;
  auto mix = [&](const void* p, size_t n) { h.add_bytes(p, n); };
  hcp::task::Observation obs = env.reset(seed);
  std::mt19937_64 actions(7);  // the same action sequence every time
  for (int k = 0; k < steps; ++k) {
    const auto& s = obs.at("state").data;
    mix(s.data(), s.size() * sizeof(float));
    const float ax = static_cast<float>(static_cast<double>(actions() % 2001) / 1000.0 - 1.0) * 0.004f;
    const hcp::task::StepResult r = env.step({ax, 0.003f});
    obs = r.obs;
    if (r.done) break;
  }
  return h.value();
}

}  // namespace

TEST_CASE("a rod inside any cylinder collides, at the start it does not", "[avoiding]") {
  AvoidingEnv env;
  CHECK_FALSE(env.collides_at(av::kStart));
  for (const av::Cylinder& c : av::kCylinders) {
    INFO(c.name);
    CHECK(env.collides_at({c.x, c.y}));
    // Touching distance = cylinder radius + rod radius: 1 mm inside collides, 1 mm outside not.
    const double touch = c.radius + av::kRodRadius;
    for (double angle : {0.0, M_PI / 2, M_PI, 1.5 * M_PI, 0.7}) {
      const double ux = std::cos(angle), uy = std::sin(angle);
      CHECK(env.collides_at({c.x + (touch - 0.001) * ux, c.y + (touch - 0.001) * uy}));
      CHECK_FALSE(env.collides_at({c.x + (touch + 0.001) * ux, c.y + (touch + 0.001) * uy}));
    }
  }
}

TEST_CASE("driving straight up from the start hits the first cylinder and ends the episode",
          "[avoiding]") {
  AvoidingEnv env;
  env.reset(0);
  hcp::task::StepResult r;
  int steps = 0;
  while (!r.done) {
    r = env.step({0.0f, 0.0125f});
    ++steps;
  }
  CHECK(r.info.at("collision") == 1.0);
  CHECK_FALSE(r.success);
  // The first cylinder's lower edge (y -0.13) minus the rod radius is 0.14 m above the start.
  CHECK(env.measured().y > -0.15);
  CHECK(env.measured().y < -0.10);
  CHECK(steps < 40);
  CHECK_THROWS_AS(env.step({0.0f, 0.0f}), hcp::Error);  // the episode is over
}

TEST_CASE("crossing the finish line succeeds on the measured position", "[avoiding]") {
  AvoidingEnv env;
  REQUIRE(env.reset_to(0, state(0.75f, 0.30f, 0.75f, 0.30f)));
  hcp::task::StepResult r;
  double previous_c = 0.30, c_at_success = 0;
  while (!r.done) {
    previous_c = env.measured().y;
    r = env.step({0.0f, 0.0125f});
    c_at_success = r.obs.at("state").data[3];
  }
  CHECK(r.success);
  CHECK(r.reward == 1.0);
  CHECK(r.info.at("collision") == 0.0);
  CHECK(c_at_success > av::kFinishY);
  CHECK(previous_c <= av::kFinishY);
  // The command runs ahead of the measured position (the controller lags).
  CHECK(r.obs.at("state").data[1] > c_at_success);
}

TEST_CASE("actions are clipped per axis and the step limit ends the episode", "[avoiding]") {
  AvoidingSettings settings;
  settings.max_steps = 5;
  AvoidingEnv env(settings);
  env.reset(0);
  const hcp::task::StepResult r = env.step({1.0f, -1.0f});
  CHECK(env.commanded().x == Approx(av::kStart.x + 0.0125).margin(1e-12));
  CHECK(env.commanded().y == Approx(av::kStart.y - 0.0125).margin(1e-12));
  CHECK(r.obs.at("state").shape == std::vector<std::int64_t>{4});
  CHECK_FALSE(r.done);
  hcp::task::StepResult last;
  for (int k = 0; k < 4; ++k) last = env.step({0.0f, 0.0f});
  CHECK(last.done);
  CHECK(last.info.at("timeout") == 1.0);
  CHECK_FALSE(last.success);
  env.reset(0);
  CHECK_THROWS_AS(env.step({0.0f}), hcp::Error);
  CHECK_THROWS_AS(env.step({NAN, 0.0f}), hcp::Error);
  CHECK_THROWS_AS(env.reset_to(0, {{"pos", {{2}, {0.5f, 0.0f}}}}), hcp::Error);
}

TEST_CASE("specs describe the state and the clipped action", "[avoiding]") {
  AvoidingEnv env;
  REQUIRE(env.observation_spec().size() == 1);
  CHECK(env.observation_spec()[0].name == "state");
  CHECK(env.observation_spec()[0].shape == std::vector<std::int64_t>{4});
  const hcp::task::ArraySpec a = env.action_spec();
  CHECK(a.shape == std::vector<std::int64_t>{2});
  CHECK(a.low == std::vector<double>{-0.0125, -0.0125});
  CHECK(a.high == std::vector<double>{0.0125, 0.0125});
  CHECK(env.max_steps() == 250);
  const auto obs = env.reset(3);
  CHECK(obs.at("state").data ==
        std::vector<float>{0.525f, -0.28f, 0.525f, -0.28f});
}

TEST_CASE("the same seed and actions give the identical trajectory", "[avoiding]") {
  AvoidingEnv env;
  const std::uint64_t a = hash_episode(env, 1, 120);
  CHECK(hash_episode(env, 1, 120) == a);
  // D3IL's env has no randomness: without start noise the seed does not matter.
  CHECK(hash_episode(env, 2, 120) == a);

  AvoidingSettings noisy;
  noisy.start_noise = 0.01;
  AvoidingEnv env_noisy(noisy);
  const std::uint64_t b = hash_episode(env_noisy, 1, 120);
  CHECK(hash_episode(env_noisy, 1, 120) == b);
  CHECK(hash_episode(env_noisy, 2, 120) != b);
  CHECK(b != a);
  // A fresh env gives the same as a reused one.
  AvoidingEnv fresh(noisy);
  CHECK(hash_episode(fresh, 1, 120) == b);
}

#ifdef HCP_WITH_OPENCV
TEST_CASE("the trace and the render follow the episode", "[avoiding]") {
  AvoidingSettings settings;
  settings.render_size = 96;
  AvoidingEnv env(settings);
  env.reset(0);
  for (int k = 0; k < 10; ++k) env.step({0.01f, 0.005f});
  const hcp::task::Path2 trace = env.trace();
  REQUIRE(trace.size() == 11);
  CHECK(trace.back().x == env.measured().x);
  const hcp::task::Image image = env.render();
  CHECK(image.width == 96);
  CHECK(image.height == 96);
  CHECK(image.rgb.size() == 96u * 96u * 3u);
  const hcp::task::Image paths = env.render_paths({trace}, {5}, 64);
  CHECK(paths.width == 64);
  CHECK(paths.rgb != env.render_paths({}, {}, 64).rgb);  // the path is drawn
  CHECK_THROWS_AS(env.render_paths({trace}, {1, 2}, 64), hcp::Error);
}
#endif  // HCP_WITH_OPENCV
