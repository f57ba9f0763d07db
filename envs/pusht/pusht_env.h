// Push-T-Sim (Diffusion Policy's Push-T, docs/envs_pusht.md) on the Box2D scene of pusht_sim.h.
//
// The agent must push the T block onto the goal pose (256, 256, pi/4).
//   observations (env.pusht.obs chooses the keys; "state" is always there):
//     "state"     [5]  = [agent x, y, block x, y, block angle in [0, 2 pi)] (px, rad), DP's layout
//     "keypoints" [20] = the 9 block keypoints (pusht_geometry.h) x, y, then agent x, y (px)
//     "image"     [3, S, S] RGB in [0, 1], S = image_size (96), no action marker
//     "agent_pos" [2]  = agent x, y (px), DP's companion of the image
//   action [2] = the target of the agent's PD controller (px), clipped to [0, 512]
//   one step = sim_hz / control_hz (10) physics steps of 1 / sim_hz (10 ms); at most 300 steps
//   coverage = area(goal T intersect block T) / area(goal T), exact on the polygons
//   reward = clip(coverage / success_threshold, 0, 1); success (and the end of the episode)
//   when coverage > success_threshold (0.95)
// Step info: "coverage", "timeout" (0/1).
//
// Reset (DP's distribution): agent x, y uniform integers in [50, 450], block x, y in [100, 400],
// angle = N(0, 1) * 2 pi - pi, then one physics step without control (DP's _set_state does one,
// which separates an agent drawn inside the block). Draws are portable (no <random>
// distributions), so the same seed gives the same episode on every platform, and the same seed
// and actions give the identical trajectory.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "envs/pusht/pusht_settings.h"
#include "envs/pusht/pusht_sim.h"
#include "hcp/task/env.h"

namespace hcp::envs::pusht {

/// DP's reset distribution for `seed`.
SimState draw_initial_state(std::uint64_t seed);

class PushTEnv : public task::Env {
 public:
  /// Throws hcp::ConfigError for inconsistent settings, or image observations in a build
  /// without OpenCV.
  explicit PushTEnv(const PushTSettings& settings = {});

  std::string name() const override { return "pusht"; }
  std::vector<task::ArraySpec> observation_spec() const override;
  task::ArraySpec action_spec() const override;
  int max_steps() const override { return settings_.max_steps; }
  /// The reward clip(coverage / 0.95, 0, 1) is DP's score: its episode maximum, averaged over
  /// episodes, is DP's mean_score.
  bool reward_is_score() const override { return true; }
  /// block_position_px, block_angle_rad (wrapped to [0, pi]) and agent_position_px.
  std::map<std::string, double> state_error(const task::Observation& a,
                                            const task::Observation& b) const override;
  /// coverage and reward (clip(coverage / threshold, 0, 1)) of the block pose in `state`.
  std::map<std::string, double> state_info(const task::Observation& obs) const override;
  /// All four keys, whichever env.pusht.obs switches on: "state" and "agent_pos" by element,
  /// "keypoints" and "image" in words.
  std::map<std::string, task::ObsDescription> describe_observations() const override;
  std::string describe_action() const override;

  task::Observation reset(std::uint64_t seed) override;
  /// Starts from the "state" of `initial` (agent and block pose, at rest). Throws hcp::Error
  /// for a missing or malformed key.
  std::optional<task::Observation> reset_to(std::uint64_t seed,
                                            const task::Observation& initial) override;
  task::StepResult step(const std::vector<float>& action) override;
  /// The agent's position in `obs` ("state"): a target that keeps it where it is.
  std::vector<float> idle_action(const task::Observation& obs) const override;

  task::Image render() const override;
  task::Path2 trace() const override { return trace_; }
  task::Image render_paths(const std::vector<task::Path2>& paths, const std::vector<int>& groups,
                           int size_px) const override;

  const PushTSettings& settings() const { return settings_; }
  /// The simulation's current state.
  SimState state() const { return sim_.state(); }
  /// Coverage of the goal by the block now.
  double coverage() const;
  int steps() const { return steps_; }

 private:
  task::Observation start_episode(const SimState& state);
  task::Observation observation() const;

  PushTSettings settings_;
  PushTSim sim_;
  bool with_keypoints_ = false;
  bool with_image_ = false;
  int steps_ = 0;
  bool started_ = false;
  bool done_ = false;
  task::Path2 trace_;  ///< agent positions, one per observation
};

}  // namespace hcp::envs::pusht
