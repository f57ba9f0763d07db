// A scripted demonstrator for Avoiding that threads the three rows in a requested mode with
// human-like variation, executed through the env like a policy.
//
// Per episode (all drawn from the seed):
//  * lateral offset: in each row a passage point inside the mode's gap, drawn from a triangular
//    distribution over the part of the gap that keeps `margin` clearance (outer gaps extend
//    `spread` beyond the cylinder), and a short straight run through the gap of random length;
//  * the path: the polyline start -> (run through row 1) -> (row 2) -> (row 3) -> a finish point
//    y 0.40..0.46 m, rounded by Chaikin corner cutting (a quadratic B-spline: smooth, and the
//    curve passes through the middle of every run); a draw is kept only if its clearance to every
//    cylinder is at least `margin` and D3IL's labeller gives the path the requested mode;
//  * timing and speed: an idle start of 0..max_pause steps, a cruising speed in
//    speed_min..speed_max (m per step) with a slow sinusoidal fluctuation, slower ahead of tight
//    turns; the speed changes by at most 0.001 m/step per step (also the ramp-up from rest).
// Closed loop, as an operator watching the rod: every act() moves the command from the observed
// des towards the next point of the path, shifted against c's sideways error from the path (the
// controller is underdamped, this damps its swing), scaled (not clipped) to the per-axis limit
// so that the direction is kept; it slows to half speed while |des - c| exceeds max_lag, and
// ahead of tight turns.
#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <vector>

#include "envs/avoiding/avoiding_settings.h"
#include "hcp/task/env.h"

namespace hcp::envs::avoiding {

/// The variation drawn for one episode.
struct ExpertPlan {
  int mode = 0;
  task::Path2 path;            ///< the commanded path, densely sampled (m)
  std::vector<double> arc;    ///< arclength at each path point (m)
  std::vector<double> curvature;  ///< turning rate at each path point (1/m)
  double min_clearance = 0;   ///< m, of the path to the cylinders (rod radius included)
  int pause_steps = 0;        ///< idle steps at the start
  double speed = 0;           ///< m per step, cruising
  double wobble = 0;          ///< relative amplitude of the speed fluctuation
  double wobble_period = 0;   ///< steps
  double wobble_phase = 0;    ///< rad
  int attempts = 0;           ///< draws until one passed the checks
};

/// Draws the plan of an episode from `start` (the first commanded position). Deterministic in
/// (seed, mode, start). Falls back to the gaps' centres if no draw passes in 200 attempts.
ExpertPlan plan_episode(const AvoidingSettings& settings, std::uint64_t seed, int mode,
                        task::Point2 start);

class AvoidingExpert : public task::Expert {
 public:
  /// Throws hcp::ConfigError for inconsistent expert settings (speed_min above speed_max, ...).
  explicit AvoidingExpert(const AvoidingSettings& settings = {});

  void reset(std::uint64_t seed, std::optional<int> mode) override;
  std::vector<float> act(const task::Observation& obs) override;
  int mode() const override { return mode_; }

  /// The plan of the current episode (made at the first act() after reset()).
  const ExpertPlan& plan() const { return plan_; }

 private:
  AvoidingSettings settings_;
  std::uint64_t seed_ = 0;
  int mode_ = 0;
  bool planned_ = false;
  ExpertPlan plan_;
  int steps_ = 0;      ///< act() calls since reset
  double s_ = 0;       ///< arclength of the path reached by the command (m)
  double speed_ = 0;   ///< speed of the last step (m per step)
  std::size_t cursor_ = 0;  ///< path index at or before s_
};

}  // namespace hcp::envs::avoiding
