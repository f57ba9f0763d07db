// Every env of the registry, through the registry alone (after mujoco_mpc's smoke test of every
// registered task and Box2D v3's determinism hash). A new env gets these checks by registering;
// its own tests (test/envs/<name>/) check what is particular to it.
#include <catch2/catch.hpp>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "envs/env_registry.h"
#include "envs/pusht/pusht_settings.h"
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

// FNV-1a, 64 bit.
struct Fnv1a {
  std::uint64_t h = 1469598103934665603ull;
  void mix(const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  void mix(const hcp::task::Observation& obs) {  // keys in order, each with its values
    for (const auto& [key, a] : obs) {
      mix(key.data(), key.size());
      mix(a.data.data(), a.data.size() * sizeof(float));
    }
  }
};

struct Rollout {
  std::uint64_t hash = 0;  ///< over the bytes of every observation and reward
  std::vector<hcp::task::Observation> observations;
};

// kSteps of the expert's actions from `seed` (the expert draws its mode from the seed).
Rollout roll_out(hcp::task::Env& env, hcp::task::Expert& expert, std::uint64_t seed) {
  Rollout r;
  Fnv1a hash;
  const std::int64_t action_size = numel(env.action_spec().shape);
  r.observations.push_back(env.reset(seed));
  expert.reset(seed, std::nullopt);
  for (int k = 0; k < kSteps; ++k) {
    hash.mix(r.observations.back());
    const std::vector<float> action = expert.act(r.observations.back());
    REQUIRE(static_cast<std::int64_t>(action.size()) == action_size);
    const hcp::task::StepResult step = env.step(action);
    hash.mix(&step.reward, sizeof step.reward);
    r.observations.push_back(step.obs);
    if (step.done) break;
  }
  hash.mix(r.observations.back());
  r.hash = hash.h;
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

Built build(const std::string& type) {
  const hcp::envs::EnvSettings settings = default_settings(type);
  return {hcp::envs::make_env(settings), hcp::envs::make_expert(settings),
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
    const Rollout r = roll_out(*env, *expert, 1);
    for (const hcp::task::Observation& obs : r.observations) check_against_spec(obs, spec);
    const int num_modes = labeller->num_modes();
    REQUIRE(num_modes >= 1);
    const hcp::task::ModeLabel label = labeller->label(r.observations);
    CHECK(label.mode >= -1);
    CHECK(label.mode < num_modes);

    // The expert takes the mode it is asked for.
    for (const int mode : {0, num_modes - 1}) {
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
    const std::uint64_t first = roll_out(*a.env, *a.expert, 11).hash;
    CHECK(roll_out(*fresh.env, *fresh.expert, 11).hash == first);
    CHECK(roll_out(*a.env, *a.expert, 11).hash == first);  // reset clears the previous episode
    CHECK(roll_out(*a.env, *a.expert, 12).hash != first);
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
