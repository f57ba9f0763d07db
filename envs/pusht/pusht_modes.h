// Push-T's two solution families (the paper counts 2 for Push-T; docs/envs_pusht.md, "Modes"):
// which way the agent goes around the block before it first pushes it.
//
// The rule reads "state" [agent x, y, block x, y, angle] of every observation in time order:
//  1. the approach ends at the first observation whose block pose differs from the first one by
//     more than 0.5 px or 0.01 rad (the first push; the block moves only while pushed), or at the
//     last observation if the block never moves;
//  2. over the approach, sum the signed angle increments of the vector from the block's centre
//     of mass (first pose, local (0, 45)) to the agent, each increment wrapped to (-pi, pi];
//  3. a sum > 0 is mode 0, "cw" (clockwise on the screen: the workspace's y axis points down),
//     a sum < 0 is mode 1, "ccw"; a sum within 1e-6 rad of 0 (the agent did not move around the
//     block at all) has no mode (-1).
// A near-straight approach is labelled by the sign of its small sweep: the side it passed.
#pragma once

#include <string>
#include <vector>

#include "hcp/task/env.h"

namespace hcp::envs::pusht {

/// The swept angle of rule step 2 (rad) and the index of the observation that ends the approach.
struct ApproachSweep {
  double angle = 0.0;
  std::size_t first_push = 0;
};

/// Steps 1 and 2 of the rule over `states` ([5] each, time order). Empty input gives 0.
ApproachSweep approach_sweep(const std::vector<std::vector<float>>& states);

/// "cw", "ccw" or "none".
std::string mode_name(int mode);

class PushTModeLabeller : public task::ModeLabeller {
 public:
  int num_modes() const override { return 2; }
  /// Throws hcp::Error when an observation has no 5-value "state".
  task::ModeLabel label(const std::vector<task::Observation>& observations) const override;
};

}  // namespace hcp::envs::pusht
