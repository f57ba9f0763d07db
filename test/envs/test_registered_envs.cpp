// Every env of the registry, through the registry alone (after mujoco_mpc's smoke test of every
// registered task and Box2D v3's determinism hash). A new env gets these checks by registering;
// its own tests (test/envs/<name>/) check what is particular to it.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "envs/env_registry.h"
#include "envs/pusht/pusht_settings.h"
#include "hcp/core/digest.h"
#include "hcp/core/error.h"

namespace {

constexpr int kSteps = 40;  // control steps of a hashed rollout (fewer where the episode ends)

// The default settings of `type`. Push-T refuses its default obs "all" (images) in a build
// without OpenCV, so there it runs on keypoints.
hcp::envs::EnvSettings default_settings(const std::string& type) {
  hcp::envs::EnvSettings s;
  s.type = type;
#ifndef HCP_WITH_OPENCV
  s.section<hcp::envs::pusht::PushTSettings>("pusht").obs = "keypoints";
#endif
  return s;
}

std::int64_t numel(const std::vector<std::int64_t>& shape) {
  std::int64_t n = 1;
  for (std::int64_t d : shape) n *= d;
  return n;
}

// Every key of `obs` in order, with its values.
void add_observation(hcp::Digest& digest, const hcp::task::Observation& obs) {
  for (const auto& [key, a] : obs) {
    digest.add(key);
    digest.add_bytes(a.data.data(), a.data.size() * sizeof(float));
  }
}

struct Rollout {
  std::uint64_t hash = 0;  ///< over the bytes of every observation and reward
  std::vector<hcp::task::Observation> observations;
};

// Element i of the action at step k: a slow, different oscillation per element inside the
// action's bounds (in [-0.5, 0.5] where it has none). The pins were made on a CPU with AVX2 and
// FMA, where glibc's libm takes its FMA variants (as do the simulators' own sin and cos).
std::vector<float> pinned_action(const hcp::task::ArraySpec& spec, int k) {
  std::vector<float> action(static_cast<std::size_t>(numel(spec.shape)));
  for (std::size_t i = 0; i < action.size(); ++i) {
    const double wave =
        0.5 + 0.45 * std::sin(0.11 * (k + 1) * static_cast<double>(i + 1) + static_cast<double>(i));
    const bool bounded = spec.low.size() == action.size() && spec.high.size() == action.size();
    action[i] = static_cast<float>(bounded ? spec.low[i] + (spec.high[i] - spec.low[i]) * wave
                                           : wave - 0.5);
  }
  return action;
}

// kSteps from `seed`: the expert's actions (it draws its mode from the seed), or pinned_action's
// stream for an env that registers no expert.
Rollout roll_out(hcp::task::Env& env, hcp::task::Expert* expert, std::uint64_t seed) {
  Rollout r;
  hcp::Digest hash;
  const hcp::task::ArraySpec spec = env.action_spec();
  const std::int64_t action_size = numel(spec.shape);
  r.observations.push_back(env.reset(seed));
  if (expert != nullptr) expert->reset(seed, std::nullopt);
  for (int k = 0; k < kSteps; ++k) {
    add_observation(hash, r.observations.back());
    const std::vector<float> action =
        expert != nullptr ? expert->act(r.observations.back()) : pinned_action(spec, k);
    REQUIRE(static_cast<std::int64_t>(action.size()) == action_size);
    const hcp::task::StepResult step = env.step(action);
    hash.add_bytes(&step.reward, sizeof step.reward);
    r.observations.push_back(step.obs);
    if (step.done) break;
  }
  add_observation(hash, r.observations.back());
  r.hash = hash.value();
  return r;
}

// The observation holds exactly the keys of the spec, each of its shape.
void check_against_spec(const hcp::task::Observation& obs,
                        const std::vector<hcp::task::ArraySpec>& spec) {
  CHECK(obs.size() == spec.size());
  for (const hcp::task::ArraySpec& s : spec) {
    INFO("key " << s.name);
    const auto it = obs.find(s.name);
    REQUIRE(it != obs.end());
    CHECK(it->second.shape == s.shape);
    CHECK(static_cast<std::int64_t>(it->second.data.size()) == numel(s.shape));
  }
}

// The three task-side objects of `type`, from its default settings.
struct Built {
  std::unique_ptr<hcp::task::Env> env;
  std::unique_ptr<hcp::task::Expert> expert;
  std::unique_ptr<hcp::task::ModeLabeller> labeller;
};

bool has_expert(const std::string& type) {
  for (const hcp::envs::EnvEntry& entry : hcp::envs::env_entries()) {
    if (entry.type == type) return entry.has_expert;
  }
  return false;
}

// The expert is null for an env that registers none.
Built build(const std::string& type) {
  const hcp::envs::EnvSettings settings = default_settings(type);
  return {hcp::envs::make_env(settings),
          has_expert(type) ? hcp::envs::make_expert(settings) : nullptr,
          hcp::envs::make_labeller(settings)};
}

}  // namespace

TEST_CASE("every registered env builds from default settings and describes its arrays",
          "[envs]") {
  for (const std::string& type : hcp::envs::env_types()) {
    INFO("env " << type);
    auto [env, expert, labeller] = build(type);
    CHECK(env->name() == type);
    CHECK(env->max_steps() > 0);
    const std::vector<hcp::task::ArraySpec> spec = env->observation_spec();
    REQUIRE_FALSE(spec.empty());

    // The record a data set keeps: every key of the spec, by element names or by a line of text.
    const std::map<std::string, hcp::task::ObsDescription> described = env->describe_observations();
    for (const hcp::task::ArraySpec& s : spec) {
      INFO("key " << s.name);
      const auto it = described.find(s.name);
      REQUIRE(it != described.end());
      const hcp::task::ObsDescription& d = it->second;
      CHECK(d.elements.empty() != d.text.empty());  // exactly one of the two
      if (!d.elements.empty()) {
        CHECK(static_cast<std::int64_t>(d.elements.size()) == numel(s.shape));
        CHECK(std::set<std::string>(d.elements.begin(), d.elements.end()).size() ==
              d.elements.size());
      }
    }
    CHECK_FALSE(env->describe_action().empty());

    // The observations keep to the spec; the labeller takes an unfinished episode.
    const Rollout r = roll_out(*env, expert.get(), 1);
    for (const hcp::task::Observation& obs : r.observations) check_against_spec(obs, spec);
    const int num_modes = labeller->num_modes();
    REQUIRE(num_modes >= 1);
    const hcp::task::ModeLabel label = labeller->label(r.observations);
    CHECK(label.mode >= -1);
    CHECK(label.mode < num_modes);

    // The expert takes the mode it is asked for.
    for (const int mode : {0, num_modes - 1}) {
      if (!expert) break;
      expert->reset(5, mode);
      CHECK(expert->mode() == mode);
    }
  }
}

TEST_CASE("every registered env: the same seed gives the identical rollout, another seed not",
          "[envs]") {
  for (const std::string& type : hcp::envs::env_types()) {
    INFO("env " << type);
    Built a = build(type), fresh = build(type);
    const std::uint64_t first = roll_out(*a.env, a.expert.get(), 11).hash;
    CHECK(roll_out(*fresh.env, fresh.expert.get(), 11).hash == first);
    // reset clears the previous episode
    CHECK(roll_out(*a.env, a.expert.get(), 11).hash == first);
    CHECK(roll_out(*a.env, a.expert.get(), 12).hash != first);
  }
}

TEST_CASE("every env this build lacks says what it needs", "[envs]") {
  for (const hcp::envs::EnvEntry& entry : hcp::envs::env_entries()) {
    INFO("env " << entry.type);
    CHECK_FALSE(entry.description.empty());
    if (entry.needs.empty()) continue;
    hcp::envs::EnvSettings settings;
    settings.type = entry.type;
    try {
      hcp::envs::make_env(settings);
      FAIL("no error for an env this build lacks");
    } catch (const hcp::ConfigError& e) {
      CHECK_THAT(std::string(e.what()), Catch::Contains(entry.type + " needs " + entry.needs));
    }
    CHECK_THAT(hcp::envs::env_types_help(), Catch::Contains(entry.type + " needs " + entry.needs));
  }
}

namespace {

// The pinned dynamics (after Box2D v3's test_determinism): kPinnedSteps control steps of a fixed
// action stream from seed kPinnedSeed, hashed over every observation, reward, done flag and info
// value. Any change of the dynamics (a simulator update, a changed default, another integrator
// setting) changes the hash. A deliberate change updates the pin here, in the same commit, and
// its message says why.
constexpr int kPinnedSteps = 100;
constexpr std::uint64_t kPinnedSeed = 3;

struct Pin {
  int steps = 0;           ///< steps taken (fewer than kPinnedSteps when the episode ended)
  std::uint64_t hash = 0;  ///< hcp::Digest (FNV-1a 64) of the rollout
};

const std::map<std::string, Pin>& pinned_rollouts() {
  static const std::map<std::string, Pin> pins = {
      {"avoiding", {100, 0xd5594114937532deull}},
      {"pusht", {100, 0x801518038f441c19ull}},
      // test/envs/toy/toy_reach.h, registered by test/experiment/test_toy_env_run.cpp when it
      // runs in the same process (with and without its expert: the same dynamics)
      {"toy_reach", {30, 0x6f6e7cbd4dc88176ull}},
      {"toy_reach_bare", {30, 0x6f6e7cbd4dc88176ull}},
  };
  return pins;
}

// The settings of a pin: the defaults, Push-T on its state vector (the same in every build).
hcp::envs::EnvSettings pinned_settings(const std::string& type) {
  hcp::envs::EnvSettings s = default_settings(type);
  if (type == "pusht") s.section<hcp::envs::pusht::PushTSettings>("pusht").obs = "state";
  return s;
}

Pin pinned_rollout(const std::string& type) {
  const std::unique_ptr<hcp::task::Env> env = hcp::envs::make_env(pinned_settings(type));
  const hcp::task::ArraySpec spec = env->action_spec();
  hcp::Digest hash;
  add_observation(hash, env->reset(kPinnedSeed));
  Pin pin;
  while (pin.steps < kPinnedSteps) {
    const hcp::task::StepResult step = env->step(pinned_action(spec, pin.steps));
    ++pin.steps;
    add_observation(hash, step.obs);
    const double flags[] = {step.reward, step.done ? 1.0 : 0.0, step.success ? 1.0 : 0.0};
    hash.add_bytes(flags, sizeof flags);
    for (const auto& [key, value] : step.info) {
      hash.add(key);
      hash.add_bytes(&value, sizeof value);
    }
    if (step.done) break;
  }
  pin.hash = hash.value();
  return pin;
}

std::string hex(std::uint64_t v) {
  char text[19];
  std::snprintf(text, sizeof text, "0x%016llx", static_cast<unsigned long long>(v));
  return text;
}

}  // namespace

TEST_CASE("every registered env: a fixed seed and action stream give the pinned rollout hash",
          "[envs]") {
  for (const std::string& type : hcp::envs::env_types()) {
    INFO("env " << type);
    const Pin got = pinned_rollout(type);
    const auto pin = pinned_rollouts().find(type);
    if (pin == pinned_rollouts().end()) {
      FAIL_CHECK("env '" << type << "' has no pinned rollout: add {" << got.steps << ", "
                         << hex(got.hash) << "ull} to pinned_rollouts() in " << __FILE__);
      continue;
    }
    INFO("the dynamics changed: pinned " << pin->second.steps << " steps, hash "
                                         << hex(pin->second.hash) << "; this build gives "
                                         << got.steps << " steps, hash " << hex(got.hash)
                                         << ". A deliberate change updates the pin in " << __FILE__
                                         << " and says why in its commit.");
    CHECK(got.steps == pin->second.steps);
    CHECK(got.hash == pin->second.hash);
    CHECK(pinned_rollout(type).hash == got.hash);  // and a second run in the process agrees
  }
}
