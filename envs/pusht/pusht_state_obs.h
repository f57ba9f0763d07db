// The `state` observation of Push-T (docs/envs_pusht.md, "Specs"): agent x, y, block x, y (px),
// then cos and sin of the block angle. DP's recorded state holds the angle itself, wrapped to
// [0, 2 pi): in DP's 206 human demos 91 episodes cross that wrap, and unwrapping each episode
// from its start ends 91 of them at pi/4 + 2 pi instead of pi/4, so a policy would see the same
// goal at two angles. (cos, sin) has neither jump. DP's 5-value layout is still read (labels,
// replay and resets of older files), never written.
#pragma once

#include <string>
#include <vector>

#include "envs/pusht/pusht_geometry.h"

namespace hcp::envs::pusht {

inline constexpr int kStateSize = 6;

/// What a `state` observation says.
struct StateObs {
  Point2 agent;  ///< px
  Pose2 block;   ///< local origin (px), angle (rad)
};

/// The 6 values of `state` for agent position `agent` and block pose `block`.
std::vector<float> state_obs_values(const Point2& agent, const Pose2& block);

/// Reads 6 values (cos, sin) or DP's 5 (angle); throws hcp::Error "<where>: ..." otherwise.
StateObs read_state_obs(const std::vector<float>& values, const std::string& where);

}  // namespace hcp::envs::pusht
