// Avoiding-Sim (D3IL's obstacle avoidance, docs/envs_avoiding.md) in MuJoCo 2.2.
//
// A rod end effector moves in the plane from (0.525, -0.28) through three rows of cylinders to
// the finish line y = 0.35 (avoiding_geometry.h).
//   observation "state" [4] = [des_x, des_y, c_x, c_y] (m): the commanded and the measured
//                  position, the layout of D3IL's demonstrations (hcp/data/d3il_import.h)
//   action [2] = change of the commanded position (m), clipped per axis to +-max_delta
//                  (0.0125 m, the largest step in D3IL's demos); the commanded position is then
//                  kept inside kWorkspaceMin..kWorkspaceMax
//   one step = `substeps` (35) MuJoCo steps of `timestep` (1 ms); at most max_steps (250) steps
//   success: c_y > 0.35 (D3IL's check_success reads the measured position current_c_pos)
//   failure: any MuJoCo contact between the rod and a cylinder, checked after every physics
//            step (D3IL checks once per control step); the step stops at the first contact
// Both end the episode; a collision wins over success. Step info: "collision" (0/1),
// "timeout" (0/1), "lag" = |des - c| (m) after the step.
//
// The env is deterministic: the same seed and actions give bit-identical trajectories. The
// seed only matters with start_noise > 0 (D3IL always starts at the same point).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "envs/avoiding/avoiding_scene.h"
#include "envs/avoiding/avoiding_settings.h"
#include "hcp/task/env.h"

namespace hcp::envs::avoiding {

class AvoidingEnv : public task::Env {
 public:
  /// Compiles the scene; throws hcp::Error when MuJoCo rejects it.
  explicit AvoidingEnv(const AvoidingSettings& settings = {});

  std::string name() const override { return "avoiding"; }
  std::vector<task::ArraySpec> observation_spec() const override;
  task::ArraySpec action_spec() const override;
  int max_steps() const override { return settings_.max_steps; }
  /// "state": des_x, des_y, c_x, c_y.
  std::map<std::string, task::ObsDescription> describe_observations() const override;
  std::string describe_action() const override;

  task::Observation reset(std::uint64_t seed) override;
  /// Starts from the "state" of `initial` (des and c as given, at rest), e.g. the first
  /// observation of a recorded episode. Throws hcp::Error for a missing or malformed key.
  std::optional<task::Observation> reset_to(std::uint64_t seed,
                                           const task::Observation& initial) override;
  task::StepResult step(const std::vector<float>& action) override;

  task::Image render() const override;
  task::Path2 trace() const override { return trace_; }
  task::Image render_paths(const std::vector<task::Path2>& paths, const std::vector<int>& groups,
                          int size_px) const override;

  const AvoidingSettings& settings() const { return settings_; }
  /// The commanded position (m).
  task::Point2 commanded() const { return des_; }
  /// The measured position (m).
  task::Point2 measured() const;
  /// Steps taken in this episode.
  int steps() const { return steps_; }
  /// True when a rod at rest at `c` touches a cylinder (MuJoCo's collision detection on a
  /// scratch copy of the state; the episode is not changed).
  bool collides_at(task::Point2 c) const;

 private:
  task::Observation observation() const;
  task::Observation start_episode(task::Point2 des, task::Point2 c);
  bool rod_touches_cylinder(const mjData& data) const;

  AvoidingSettings settings_;
  MjModelPtr model_;
  MjDataPtr data_;
  mutable MjDataPtr probe_;  ///< scratch state for collides_at()
  int rod_geom_ = -1;
  std::vector<int> cylinder_geoms_;
  task::Point2 des_;     ///< commanded position (m)
  task::Point2 target_;  ///< what the actuators track during the next step (m)
  int steps_ = 0;
  bool started_ = false;
  bool done_ = false;
  task::Path2 trace_;    ///< measured positions, one per observation
};

}  // namespace hcp::envs::avoiding
