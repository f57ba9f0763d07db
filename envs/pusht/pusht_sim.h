// Push-T's physics in Box2D 2.4, mirroring Diffusion Policy's pymunk scene
// (docs/envs_pusht.md, "Scene"):
//  * a kinematic circular agent (radius 15) whose velocity a PD law drives towards the commanded
//    target at every physics step: v += (k_p (target - p) + k_v (0 - v)) dt (DP's step());
//  * the T block, dynamic, mass 1, centre of mass local (0, 45), inertia 2550 (DP's add_tee);
//  * four static walls, the segments at 5 and 506 with radius 2;
//  * no gravity, frictionless contacts (DP sets friction on the block's body, not its shapes, so
//    its shapes keep pymunk's default 0), no restitution;
//  * the block's velocity is zeroed before every physics step (pymunk's space.damping = 0): it
//    moves only while the agent pushes it (quasi-static).
// One control step = sim_hz / control_hz physics steps of 1 / sim_hz s.
//
// Box2D is tuned for objects of 0.1..10 units, so the world is simulated at 20 px per unit; all
// of this class's inputs and outputs are in pixels. The whole state is SimState: set_state()
// rebuilds the Box2D world, so a simulation started from a state depends on nothing else (the
// determinism of the env, and the expert's planning model).
#pragma once

#include <memory>

#include "envs/pusht/pusht_geometry.h"
#include "envs/pusht/pusht_settings.h"

class b2World;
class b2Body;

namespace hcp::envs::pusht {

/// Everything that determines the future of the simulation.
struct SimState {
  Point2 agent;           ///< px
  Point2 agent_velocity;  ///< px / s
  Pose2 block;            ///< local origin (px) and angle (rad)
};

class PushTSim {
 public:
  /// Throws hcp::ConfigError when sim_hz is not a multiple of control_hz.
  explicit PushTSim(const PushTSettings& settings = {});
  ~PushTSim();
  PushTSim(const PushTSim&) = delete;
  PushTSim& operator=(const PushTSim&) = delete;

  /// Rebuilds the world in `state` (fresh contacts, nothing carried over).
  void set_state(const SimState& state);
  SimState state() const;

  /// One physics step of 1 / sim_hz s towards `target` (px).
  void physics_step(Point2 target);
  /// One control step: sim_hz / control_hz physics steps towards `target` (px).
  void control_step(Point2 target);
  int substeps() const { return substeps_; }

  /// True when the agent's circle and the block overlap or touch (Box2D's contact list).
  bool agent_touches_block() const;

 private:
  PushTSettings settings_;
  int substeps_ = 10;
  std::unique_ptr<b2World> world_;
  b2Body* agent_ = nullptr;
  b2Body* block_ = nullptr;
};

}  // namespace hcp::envs::pusht
