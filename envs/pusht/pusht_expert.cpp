#include "envs/pusht/pusht_expert.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "envs/pusht/pusht_state_obs.h"
#include "hcp/core/error.h"
#include "hcp/core/seeding.h"

namespace hcp::envs::pusht {
namespace {

constexpr double kTeeReach = 75.0;         // px, farthest point of the T from its centre of mass
constexpr double kFirstSweepJitter = 0.5;  // rad, per-episode extra of the least first sweep
constexpr double kReplanMovedPx = 0.3;     // block motion that invalidates a plan while travelling
constexpr double kReplanMovedRad = 0.005;
constexpr double kArriveSpeed = 30.0;  // px/s, the agent must be this slow to start a push
constexpr double kBackOff = 12.0;      // px, step away from the T when every move is blocked
constexpr int kOrbitTries = 4;         // orbit targets tried, orbit_step * (1, 3/4, 1/2, 1/4)
constexpr double kReachStep = 0.05;    // rad, resolution of the orbit's reach
constexpr double kLeastSweep = 0.2;    // rad, least sweep of the first approach

double dist(Point2 a, Point2 b) { return std::hypot(a.x - b.x, a.y - b.y); }

double bearing(Point2 centre, Point2 p) { return std::atan2(p.y - centre.y, p.x - centre.x); }

Point2 clamp_to_workspace(Point2 p) {
  return {std::clamp(p.x, 0.0, kWorkspaceSize), std::clamp(p.y, 0.0, kWorkspaceSize)};
}

double segment_distance(Point2 p, Point2 a, Point2 b) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double t =
      std::clamp(((p.x - a.x) * dx + (p.y - a.y) * dy) / (dx * dx + dy * dy), 0.0, 1.0);
  return std::hypot(p.x - a.x - t * dx, p.y - a.y - t * dy);
}

// Signed distance from p to the outline `w` (negative inside) minus the agent's radius: the gap
// between the agent's circle at p and the T.
double agent_gap(Point2 p, const Polygon& w) {
  double d = std::numeric_limits<double>::infinity();
  bool inside = false;
  for (size_t i = 0, j = w.size() - 1; i < w.size(); j = i++) {
    d = std::min(d, segment_distance(p, w[j], w[i]));
    if ((w[i].y > p.y) != (w[j].y > p.y) &&
        p.x < w[j].x + (p.y - w[j].y) * (w[i].x - w[j].x) / (w[i].y - w[j].y)) {
      inside = !inside;
    }
  }
  return (inside ? -d : d) - kAgentRadius;
}

// The pose error that the planner minimizes (px): centre-of-mass distance and the angle error
// times the radius of gyration.
double pose_error(const Pose2& block) {
  static const double gyration = std::sqrt(tee_inertia());
  const Pose2 goal = goal_pose();
  const Point2 c = to_world(block, tee_centre_of_mass());
  const Point2 g = to_world(goal, tee_centre_of_mass());
  const double a = wrap_angle(block.angle - goal.angle) * gyration;
  return std::sqrt((c.x - g.x) * (c.x - g.x) + (c.y - g.y) * (c.y - g.y) + a * a);
}

double orbit_radius(const PushTExpertSettings& e) {
  return kTeeReach + kAgentRadius + e.orbit_clearance;
}

Point2 orbit_point(Point2 com, double radius, double angle) {
  return clamp_to_workspace({com.x + radius * std::cos(angle), com.y + radius * std::sin(angle)});
}

// How far round (rad, up to 2 pi) the orbit from bearing `from` in `direction` (+1 / -1) stays
// `gap` px off the T (a wall can leave no room between it and the block).
double orbit_reach(Point2 com, double radius, const Polygon& world, double from, double direction,
                   double gap) {
  for (double turn = kReachStep; turn < 2 * kPi; turn += kReachStep) {
    if (agent_gap(orbit_point(com, radius, from + direction * turn), world) < gap) return turn;
  }
  return 2 * kPi;
}

}  // namespace

PushTExpert::PushTExpert(const PushTSettings& settings) : settings_(settings), model_(settings) {
  const PushTExpertSettings& e = settings_.expert;
  if (2 * e.min_depth > e.max_depth) {
    throw ConfigError("env.pusht.expert: max_depth (" + std::to_string(e.max_depth) +
                      ") must be at least twice min_depth (" + std::to_string(e.min_depth) + ")");
  }
}

void PushTExpert::reset(std::uint64_t seed, std::optional<int> mode) {
  std::mt19937_64 rng = make_rng(seed, "pusht/expert");
  const double mode_draw = unit_uniform(rng);
  mode_ = mode ? *mode : static_cast<int>(mode_draw * 2.0);
  sample_phase_ = unit_uniform(rng);
  first_sweep_ = settings_.expert.min_first_sweep + kFirstSweepJitter * unit_uniform(rng);
  started_ = false;
  pushed_ = false;
  have_push_ = false;
  push_step_ = -1;
  velocity_ = {0, 0};
  swept_ = 0;
}

PushTExpert::Push PushTExpert::plan(Point2 agent, const Pose2& block, bool in_mode) const {
  const PushTExpertSettings& e = settings_.expert;
  const Polygon& local = tee_outline_local();
  const Polygon world = to_world(block, local);
  const Point2 com = to_world(block, tee_centre_of_mass());
  const double agent_bearing = bearing(com, agent);
  const double agent_radius = dist(agent, com);
  const double direction = mode_ == 0 ? 1.0 : -1.0;
  const double orbit = orbit_radius(e);
  // In the mode: the pre-push point must lie within the requested direction's reach.
  const double reach =
      in_mode ? orbit_reach(com, orbit, world, agent_bearing, direction, e.travel_gap) : 2 * kPi;
  const double least_turn = std::min(first_sweep_, 0.5 * reach);
  // Push depths: geometric from min_depth to depth_per_error times the pose error (within
  // [2 min_depth, max_depth]): fine pushes near the goal.
  const double error = pose_error(block);
  const double top = std::clamp(e.depth_per_error * error, 2 * e.min_depth, e.max_depth);
  std::vector<double> depths;
  for (int k = 0; k < e.num_depths; ++k) {
    depths.push_back(e.min_depth * std::pow(top / e.min_depth, k / (e.num_depths - 1.0)));
  }

  // The best improving push by score, and the push of the least error after it in case none
  // improves.
  Push improving, fallback;
  improving.block = fallback.block = block;
  improving.in_mode = fallback.in_mode = in_mode;
  improving.score = fallback.score = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < local.size(); ++i) {
    const Point2 a = local[i], b = local[(i + 1) % local.size()];
    const double length = dist(a, b);
    // Inward normal: the outline runs clockwise on the screen (y down), the inside on the left
    // of (b - a) rotated by +90 degrees.
    const Point2 n_local{-(b.y - a.y) / length, (b.x - a.x) / length};
    const double c = std::cos(block.angle), s = std::sin(block.angle);
    const Point2 n{c * n_local.x - s * n_local.y, s * n_local.x + c * n_local.y};
    for (double t = sample_phase_ * e.contact_spacing; t < length; t += e.contact_spacing) {
      const Point2 contact =
          to_world(block, {a.x + (b.x - a.x) * t / length, a.y + (b.y - a.y) * t / length});
      const double off = kAgentRadius + e.pre_push_gap;
      const Point2 pre{contact.x - n.x * off, contact.y - n.y * off};
      if (pre.x < 0 || pre.y < 0 || pre.x > kWorkspaceSize || pre.y > kWorkspaceSize) continue;
      if (agent_gap(pre, world) < e.pre_push_gap - 0.5) continue;  // a concave corner
      double turn = wrap_angle(bearing(com, pre) - agent_bearing);
      if (in_mode) {
        turn = direction * turn;
        if (turn < 0) turn += 2 * kPi;  // the way round in the requested direction
        if (turn < least_turn || turn > reach) continue;
      }
      const double travel = orbit * std::abs(turn) + std::abs(agent_radius - dist(pre, com));
      for (double depth : depths) {
        const Point2 target{pre.x + n.x * (e.pre_push_gap + depth),
                            pre.y + n.y * (e.pre_push_gap + depth)};
        model_.set_state({pre, {0, 0}, block});
        for (int k = 0; k < e.push_steps; ++k) model_.control_step(clamp_to_workspace(target));
        const double after = pose_error(model_.state().block);
        const double score = after + e.travel_weight * error * travel;
        Push& slot = after < error ? improving : fallback;
        if ((after < error ? score : after) < slot.score) {
          slot.pre = pre;
          slot.target = clamp_to_workspace(target);
          slot.score = after < error ? score : after;
        }
      }
    }
  }
  return std::isfinite(improving.score) ? improving : fallback;
}

double PushTExpert::predicted_gap(Point2 agent, Point2 velocity, Point2 target,
                                  const Pose2& block) const {
  const Polygon world = to_world(block, tee_outline_local());
  const double dt = 1.0 / settings_.sim_hz;
  const int steps = (settings_.expert.push_steps + 3) * model_.substeps();
  double least = std::numeric_limits<double>::infinity();
  Point2 p = agent, v = velocity;
  for (int k = 0; k < steps; ++k) {
    v.x += (settings_.k_p * (target.x - p.x) - settings_.k_v * v.x) * dt;
    v.y += (settings_.k_p * (target.y - p.y) - settings_.k_v * v.y) * dt;
    p.x += v.x * dt;
    p.y += v.y * dt;
    least = std::min(least, agent_gap(p, world));
  }
  return least;
}

Point2 PushTExpert::travel_target(Point2 agent, Point2 velocity, const Pose2& block) const {
  const PushTExpertSettings& e = settings_.expert;
  const Polygon world = to_world(block, tee_outline_local());
  const Point2 com = to_world(block, tee_centre_of_mass());
  // Starting next to the T (after a push), a path that does not close in on it is fine.
  const double need = std::min(e.travel_gap, agent_gap(agent, world) - 0.1);
  const double to_pre = wrap_angle(bearing(com, push_.pre) - bearing(com, agent));
  double direction = to_pre >= 0 ? 1.0 : -1.0;
  bool direct_allowed = true;
  if (push_.in_mode) {
    direction = mode_ == 0 ? 1.0 : -1.0;
    // The straight move sweeps to_pre; the labeller must still see the requested sign.
    direct_allowed = direction * (swept_ + to_pre) >= kLeastSweep;
  }
  if (direct_allowed && predicted_gap(agent, velocity, push_.pre, block) >= need) return push_.pre;
  const double radius = orbit_radius(e);
  const double here = bearing(com, agent);
  // After the first push a way round blocked by a wall is left for the other one.
  if (pushed_ &&
      orbit_reach(com, radius, world, here, direction, e.travel_gap) < std::abs(to_pre)) {
    direction = -direction;
  }
  // Not past the pre-push point's bearing: from there the straight move in is clear.
  const double ahead = direction * to_pre > 0 ? direction * to_pre : 2 * kPi + direction * to_pre;
  const double stride = std::min(e.orbit_step, std::max(ahead, e.orbit_step / kOrbitTries));
  for (int k = 0; k < kOrbitTries; ++k) {
    const double step = stride * (kOrbitTries - k) / kOrbitTries;
    const Point2 target = orbit_point(com, radius, here + direction * step);
    if (predicted_gap(agent, velocity, target, block) >= need) return target;
  }
  const double r = std::max(dist(agent, com), 1e-9);
  return clamp_to_workspace(
      {agent.x + (agent.x - com.x) / r * kBackOff, agent.y + (agent.y - com.y) / r * kBackOff});
}

std::vector<float> PushTExpert::act(const task::Observation& obs) {
  const auto it = obs.find("state");
  if (it == obs.end()) throw Error("pusht expert: the observation has no 'state'");
  const StateObs s = read_state_obs(it->second.data, "pusht expert");
  const Point2 agent = s.agent;
  const Pose2 block = s.block;
  if (!started_) {
    started_ = true;
    first_block_ = block;
    last_agent_ = agent;
  } else {
    // Replay the last control step's PD law: the agent is kinematic, so contacts never change
    // its velocity.
    const double dt = 1.0 / settings_.sim_hz;
    Point2 p = last_agent_;
    for (int k = 0; k < model_.substeps(); ++k) {
      velocity_.x += (settings_.k_p * (last_action_.x - p.x) - settings_.k_v * velocity_.x) * dt;
      velocity_.y += (settings_.k_p * (last_action_.y - p.y) - settings_.k_v * velocity_.y) * dt;
      p.x += velocity_.x * dt;
      p.y += velocity_.y * dt;
    }
  }
  if (!pushed_) {
    const Point2 com = to_world(first_block_, tee_centre_of_mass());
    swept_ += wrap_angle(bearing(com, agent) - bearing(com, last_agent_));
  }
  if (!pushed_ && (dist({block.x, block.y}, {first_block_.x, first_block_.y}) > 0.5 ||
                   std::abs(wrap_angle(block.angle - first_block_.angle)) > 0.01)) {
    pushed_ = true;
  }

  Point2 action;
  if (push_step_ >= 0 && push_step_ < settings_.expert.push_steps) {
    action = push_.target;
    ++push_step_;
  } else {
    const bool moved =
        have_push_ && (dist({block.x, block.y}, {push_.block.x, push_.block.y}) > kReplanMovedPx ||
                       std::abs(wrap_angle(block.angle - push_.block.angle)) > kReplanMovedRad);
    if (!have_push_ || push_step_ >= 0 || moved) {
      push_ = plan(agent, block, !pushed_);
      // No push within the requested direction's reach (a wall in the way): any push.
      if (!std::isfinite(push_.score)) push_ = plan(agent, block, false);
      HCP_CHECK(std::isfinite(push_.score), "pusht expert: no candidate push");
      have_push_ = true;
      push_step_ = -1;
    }
    if (dist(agent, push_.pre) < settings_.expert.arrive_tol &&
        std::hypot(velocity_.x, velocity_.y) < kArriveSpeed) {
      action = push_.target;
      push_step_ = 1;
    } else {
      action = travel_target(agent, velocity_, block);
    }
  }
  last_agent_ = agent;
  last_action_ = action;
  return {static_cast<float>(action.x), static_cast<float>(action.y)};
}

}  // namespace hcp::envs::pusht
