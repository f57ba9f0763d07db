// A scripted demonstrator for Push-T: greedy push planning with the simulation itself as model.
//
// The expert acts from the "state" observation only. It repeats two phases:
//  * plan: candidate contact points lie every `contact_spacing` px along the T's outline (the
//    first one at a per-episode offset drawn from the seed); each is pushed along its edge's
//    inward normal from its pre-push point (the agent's circle `pre_push_gap` px off the edge),
//    to `num_depths` depths past touching, geometric from `min_depth` to `depth_per_error` times
//    the current pose error (within [2 min_depth, max_depth]): pushes get finer near the goal.
//    Every candidate is simulated in a private PushTSim from the observed block pose, the agent
//    at rest at the pre-push point commanding the push target for `push_steps` control steps.
//    The pose error is sqrt(|com - goal com|^2 + (r angle error)^2), r = sqrt(inertia / mass)
//    = 50.5 px. Among the pushes that reduce the error, the lowest score wins: error after +
//    `travel_weight` x current error x the estimated travel to the pre-push point (orbit radius
//    x bearing change + radial change); if none reduces it, the least error after. Pre-push
//    points inside the T's inflated outline (concave corners) or off the workspace are skipped.
//  * travel, then push: the agent goes to the pre-push point and, once within `arrive_tol` px of
//    it and slow, commands the push target for `push_steps` steps; then it plans again.
//    Travelling, a target is taken only if the agent's predicted path towards it (the PD law
//    integrated from the agent's velocity, which the expert tracks by replaying its own actions:
//    the agent is kinematic) keeps `travel_gap` px off the T (or does not close in, right after a
//    push): the pre-push point itself when it qualifies, else a point up to `orbit_step` rad
//    further round the orbit circle about the centre of mass (radius: the T's farthest point,
//    75 px, + agent radius + `orbit_clearance`; never past the pre-push point's bearing), nearer
//    ones if that is blocked, else a step straight away from the T. The orbit goes the shorter
//    way round, or the other when a wall leaves no room on that side.
// The mode (pusht_modes.h): before the first push the orbit goes the requested way (mode 0
// "cw": the agent's bearing about the centre of mass increases in the y-down frame; mode 1
// "ccw": it decreases); the first push is chosen only among pre-push points between
// `min_first_sweep` (+ a per-episode draw of up to 0.5 rad) and the orbit's reach (where a wall
// blocks it) further round that way, and the straight move in is taken only while the sweep so
// far plus the straight move's keeps the requested sign by 0.2 rad. If no push is reachable that
// way, any push is taken (the episode may then get the other label).
// If the block moves while travelling (an unplanned touch), the expert plans again.
// Deterministic: (seed, mode) and the observations fix every action.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "envs/pusht/pusht_geometry.h"
#include "envs/pusht/pusht_settings.h"
#include "envs/pusht/pusht_sim.h"
#include "hcp/task/env.h"

namespace hcp::envs::pusht {

class PushTExpert : public task::Expert {
 public:
  explicit PushTExpert(const PushTSettings& settings = {});

  void reset(std::uint64_t seed, std::optional<int> mode) override;
  std::vector<float> act(const task::Observation& obs) override;
  int mode() const override { return mode_; }

 private:
  /// One chosen push: go to `pre` at rest, then command `target` for push_steps steps.
  struct Push {
    Point2 pre;
    Point2 target;
    Pose2 block;        ///< the block pose it was planned from
    bool in_mode = false;  ///< before the first push, reached the requested mode's way round
    double score = 0;
  };

  /// The best push from `block` (score infinite when none qualifies); `in_mode`: only pushes
  /// that the agent at `agent` reaches going round the requested mode's way.
  Push plan(Point2 agent, const Pose2& block, bool in_mode) const;
  /// The travel target towards push_.pre from `agent` moving at `velocity`.
  Point2 travel_target(Point2 agent, Point2 velocity, const Pose2& block) const;
  /// The least gap between the agent's circle and the T along the predicted path towards
  /// `target` over push_steps + 3 control steps.
  double predicted_gap(Point2 agent, Point2 velocity, Point2 target, const Pose2& block) const;

  PushTSettings settings_;
  mutable PushTSim model_;
  int mode_ = 0;
  double sample_phase_ = 0;  ///< in [0, 1): offset of the contact points, in contact_spacing
  double first_sweep_ = 0;   ///< rad, least sweep before the first push
  // Episode state.
  bool started_ = false;
  Pose2 first_block_;        ///< the block pose of the first observation
  bool pushed_ = false;      ///< the block has moved since the first observation
  double swept_ = 0;         ///< rad, the labeller's sweep so far (until the first push)
  Point2 last_agent_;        ///< observed agent position of the previous act()
  Point2 velocity_;          ///< the agent's velocity (px/s), replayed from the actions
  Point2 last_action_;
  Push push_;
  bool have_push_ = false;
  int push_step_ = -1;       ///< control steps into the push; -1 while travelling
};

}  // namespace hcp::envs::pusht
