// The `env.avoiding:` section: the Avoiding scene's simulation, its position controller and the
// scripted expert. Every default is D3IL's where D3IL has the number (cited), else measured here
// (docs/envs_avoiding.md). No MuJoCo needed: this header is compiled in every build.
#pragma once

#include <cstdint>

#include "hcp/core/settings_io.h"

namespace hcp::envs::avoiding {

/// The position controller that makes the measured position c follow the commanded one (des):
/// per axis a PD law on a point mass, F = kp (target - c) - kd dc/dt with kp = m w^2 and
/// kd = 2 zeta m w (w = 2 pi frequency_hz), applied by MuJoCo position actuators and joint
/// damping. D3IL's Panda runs a soft Cartesian impedance controller; the defaults are fitted to
/// the 8 sample demonstrations of D3IL (docs/envs_avoiding.md, "Controller": they match the
/// demos' mean and p95 of |des - c| and the ratio of c's path length to des's).
struct ControllerSettings {
  double frequency_hz = 1.265;  ///< natural frequency of the PD loop (Hz), fitted
  double damping_ratio = 0.25;  ///< 1 = critically damped; D3IL's c overshoots (fitted 0.25)
  double max_accel = 0.0;       ///< m/s^2, force limit / mass; 0 = unlimited
  int command_delay = 0;        ///< control steps before a command reaches the actuators (0 or 1)
};

template <class V>
void visit_fields(V& v, ControllerSettings& s) {
  v.field("frequency_hz", s.frequency_hz, Rule().min(0.1).max(100));
  v.field("damping_ratio", s.damping_ratio, Rule().min(0.05).max(10));
  v.field("max_accel", s.max_accel, Rule().min(0));
  v.field("command_delay", s.command_delay, Rule().min(0).max(1));
}

/// The scripted expert (envs/avoiding/avoiding_expert.h): how its paths vary between episodes.
struct ExpertSettings {
  double speed_min = 0.0095;   ///< m per control step, slowest episode (D3IL demos: 0.010-0.012)
  double speed_max = 0.0125;   ///< m per control step, fastest episode
  double speed_wobble = 0.12;  ///< relative amplitude of the slow speed fluctuation within an episode
  double margin = 0.012;       ///< m, least planned clearance between rod and cylinder surfaces
  double spread = 0.045;       ///< m, how far outside the outer cylinders a path may pass
  int max_pause = 8;           ///< control steps, longest idle start (D3IL demos idle 0-9 steps)
  double max_lag = 0.035;      ///< m, the expert slows down while |des - c| exceeds this
};

template <class V>
void visit_fields(V& v, ExpertSettings& s) {
  v.field("speed_min", s.speed_min, Rule().min(0.001).max(0.05));
  v.field("speed_max", s.speed_max, Rule().min(0.001).max(0.05));
  v.field("speed_wobble", s.speed_wobble, Rule().min(0).max(0.5));
  v.field("margin", s.margin, Rule().min(0).max(0.03));
  v.field("spread", s.spread, Rule().min(0).max(0.15));
  v.field("max_pause", s.max_pause, Rule().min(0).max(100));
  v.field("max_lag", s.max_lag, Rule().min(0.005).max(1));
}

struct AvoidingSettings {
  int max_steps = 250;          ///< control steps per episode (D3IL max_steps_per_episode)
  int substeps = 35;            ///< physics steps per control step (D3IL n_substeps)
  double timestep = 0.001;      ///< s, one physics step (D3IL dt)
  double max_delta = 0.0125;    ///< m, per-axis clip of an action (the largest step in D3IL's demos)
  double start_noise = 0.0;     ///< m, start drawn uniformly within +-this per axis (D3IL: 0)
  int render_size = 256;        ///< px, side of the square image render() returns
  ControllerSettings controller;  ///< how c follows des
  ExpertSettings expert;          ///< the scripted demonstrator
};

template <class V>
void visit_fields(V& v, AvoidingSettings& s) {
  v.field("max_steps", s.max_steps, Rule().min(1).max(100000));
  v.field("substeps", s.substeps, Rule().min(1).max(1000));
  v.field("timestep", s.timestep, Rule().min(1e-5).max(0.01));
  v.field("max_delta", s.max_delta, Rule().min(1e-4).max(0.1));
  v.field("start_noise", s.start_noise, Rule().min(0).max(0.05));
  v.field("render_size", s.render_size, Rule().min(32).max(4096));
  v.section("controller", s.controller);
  v.section("expert", s.expert);
}

}  // namespace hcp::envs::avoiding
