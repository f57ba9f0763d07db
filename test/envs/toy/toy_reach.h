// A toy env registered from the test folder, as docs/architecture.md's "How to add an env"
// describes: a point in the plane steps towards a goal. It has what an env must have (an Env,
// an Expert for demonstrations, one registration call) and leaves out what is optional: no
// settings section, no renderer (render, trace and render_paths keep their "not drawn"
// defaults) and no mode labeller (one mode). test/experiment/test_toy_env_run.cpp runs it
// through `hcp run`'s pipeline.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "envs/env_registry.h"
#include "hcp/task/env.h"

namespace hcp::test::toy_reach {

constexpr double kGoalX = 1.0, kGoalY = 0.5;
constexpr double kMaxDelta = 0.1;  // per step and axis
constexpr double kGoalRadius = 0.1;

// The agent starts near the origin (a seeded offset) and succeeds within kGoalRadius of the
// goal. Observation "state" = [x, y]; action = [dx, dy], each clipped to +-kMaxDelta.
class ToyReachEnv : public task::Env {
 public:
  explicit ToyReachEnv(std::string name = "toy_reach") : name_(std::move(name)) {}
  std::string name() const override { return name_; }
  std::vector<task::ArraySpec> observation_spec() const override {
    return {{"state", {2}, {}, {}}};
  }
  task::ArraySpec action_spec() const override {
    return {"action", {2}, {-kMaxDelta, -kMaxDelta}, {kMaxDelta, kMaxDelta}};
  }
  int max_steps() const override { return 30; }
  std::map<std::string, task::ObsDescription> describe_observations() const override {
    task::ObsDescription state;
    state.elements = {"x", "y"};
    return {{"state", state}};
  }
  std::string describe_action() const override { return "dx, dy: the step of the point"; }

  task::Observation reset(std::uint64_t seed) override {
    std::mt19937_64 rng(seed);
    x_ = 0.1 * static_cast<double>(rng() % 1001) / 1000.0 - 0.05;
    y_ = 0.1 * static_cast<double>(rng() % 1001) / 1000.0 - 0.05;
    steps_ = 0;
    return obs();
  }
  task::StepResult step(const std::vector<float>& action) override {
    x_ += std::clamp(static_cast<double>(action.at(0)), -kMaxDelta, kMaxDelta);
    y_ += std::clamp(static_cast<double>(action.at(1)), -kMaxDelta, kMaxDelta);
    ++steps_;
    task::StepResult r;
    r.obs = obs();
    r.success = std::hypot(x_ - kGoalX, y_ - kGoalY) < kGoalRadius;
    r.reward = r.success ? 1.0 : 0.0;
    r.done = r.success || steps_ >= max_steps();
    return r;
  }

 private:
  task::Observation obs() const {
    return {{"state", {{2}, {static_cast<float>(x_), static_cast<float>(y_)}}}};
  }
  std::string name_;
  double x_ = 0.0, y_ = 0.0;
  int steps_ = 0;
};

// Heads for the goal at 0.08 per step, swerving sideways by a seeded phase (so demonstrations
// differ), and never asked for a mode: the env has one.
class ToyReachExpert : public task::Expert {
 public:
  void reset(std::uint64_t seed, std::optional<int>) override {
    phase_ = static_cast<double>(seed % 628) / 100.0;
    k_ = 0;
  }
  std::vector<float> act(const task::Observation& obs) override {
    const std::vector<float>& s = obs.at("state").data;
    const double dx = kGoalX - s[0], dy = kGoalY - s[1];
    const double norm = std::max(std::hypot(dx, dy), 1e-9);
    const double side = 0.03 * std::sin(phase_ + 0.4 * k_++);
    return {static_cast<float>(0.08 * dx / norm - side * dy / norm),
            static_cast<float>(0.08 * dy / norm + side * dx / norm)};
  }
  int mode() const override { return 0; }

 private:
  double phase_ = 0.0;
  int k_ = 0;
};

// The one registration call (envs/env_registry.h): no section, no labeller.
inline void register_toy_reach() {
  envs::EnvFactory factory;
  factory.make_env = [](const envs::EnvSettings&) { return std::make_unique<ToyReachEnv>(); };
  factory.make_expert = [](const envs::EnvSettings&) { return std::make_unique<ToyReachExpert>(); };
  envs::register_env("toy_reach", std::move(factory), "a point reaching a goal (test/envs/toy)");
}

}  // namespace hcp::test::toy_reach
