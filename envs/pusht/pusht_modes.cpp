#include "envs/pusht/pusht_modes.h"

#include <cmath>

#include "envs/pusht/pusht_geometry.h"
#include "envs/pusht/pusht_state_obs.h"
#include "hcp/core/error.h"

namespace hcp::envs::pusht {
namespace {

constexpr double kLabelMovedPx = 0.5;
constexpr double kLabelMovedRad = 0.01;
constexpr double kNoSweep = 1e-6;

Pose2 block_of(const std::vector<float>& s) { return read_state_obs(s, "pusht labeller").block; }

}  // namespace

ApproachSweep approach_sweep(const std::vector<std::vector<float>>& states) {
  ApproachSweep out;
  if (states.empty()) return out;
  const Pose2 first = block_of(states.front());
  const Point2 centre = to_world(first, tee_centre_of_mass());
  const auto bearing = [&](const std::vector<float>& s) {
    return std::atan2(s[1] - centre.y, s[0] - centre.x);
  };
  out.first_push = states.size() - 1;
  for (size_t k = 1; k < states.size(); ++k) {
    const Pose2 b = block_of(states[k]);
    const bool moved = std::hypot(b.x - first.x, b.y - first.y) > kLabelMovedPx ||
                       std::abs(wrap_angle(b.angle - first.angle)) > kLabelMovedRad;
    out.angle += wrap_angle(bearing(states[k]) - bearing(states[k - 1]));
    if (moved) {
      out.first_push = k;
      break;
    }
  }
  return out;
}

std::string mode_name(int mode) {
  if (mode == 0) return "cw";
  if (mode == 1) return "ccw";
  return "none";
}

task::ModeLabel PushTModeLabeller::label(const std::vector<task::Observation>& observations) const {
  std::vector<std::vector<float>> states;
  states.reserve(observations.size());
  for (size_t k = 0; k < observations.size(); ++k) {
    const auto it = observations[k].find("state");
    if (it == observations[k].end()) {
      throw Error("pusht labeller: observation " + std::to_string(k) + " has no 'state'");
    }
    read_state_obs(it->second.data, "pusht labeller: observation " + std::to_string(k));
    states.push_back(it->second.data);
  }
  const ApproachSweep sweep = approach_sweep(states);
  task::ModeLabel label;
  if (sweep.angle > kNoSweep) label.mode = 0;
  if (sweep.angle < -kNoSweep) label.mode = 1;
  label.choices = {label.mode};
  label.name = mode_name(label.mode);
  return label;
}

}  // namespace hcp::envs::pusht
