#include "envs/pusht/pusht_state_obs.h"

#include <cmath>

#include "hcp/core/error.h"

namespace hcp::envs::pusht {

std::vector<float> state_obs_values(const Point2& agent, const Pose2& block) {
  return {static_cast<float>(agent.x),
          static_cast<float>(agent.y),
          static_cast<float>(block.x),
          static_cast<float>(block.y),
          static_cast<float>(std::cos(block.angle)),
          static_cast<float>(std::sin(block.angle))};
}

StateObs read_state_obs(const std::vector<float>& v, const std::string& where) {
  StateObs s;
  if (v.size() == static_cast<std::size_t>(kStateSize)) {
    s.agent = {v[0], v[1]};
    s.block = {v[2], v[3], std::atan2(static_cast<double>(v[5]), static_cast<double>(v[4]))};
  } else if (v.size() == 5) {
    s.agent = {v[0], v[1]};
    s.block = {v[2], v[3], v[4]};
  } else {
    throw Error(where + ": 'state' has " + std::to_string(v.size()) +
                " values, expected 6 [agent x, y, block x, y, cos, sin] (or DP's 5, with the "
                "angle)");
  }
  return s;
}

}  // namespace hcp::envs::pusht
