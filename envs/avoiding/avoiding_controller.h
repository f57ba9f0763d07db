// The position controller of the Avoiding env, as numbers for the MJCF scene.
//
// D3IL moves a Panda's rod with a Cartesian impedance controller; the robot's measured position
// c trails the commanded one (des) and overshoots after a change of direction (the 8 sample
// demonstrations of D3IL: mean |des - c| 0.021 m, p95 0.052 m; c's path 7% longer than des's). We replace the
// arm by a point mass on two slide joints under a PD law per axis,
//   m d2c/dt2 = kp (target - c) - kd dc/dt,   kp = m w^2,  kd = 2 zeta m w,  w = 2 pi f,
// optionally force-limited, with the command reaching the actuators `command_delay` control steps
// after it was given (0 fits D3IL's demos best). The mass is arbitrary (only kp/m and kd/m shape
// the response): 1 kg. The fit (1.265 Hz, damping ratio 0.25) is in docs/envs_avoiding.md.
#pragma once

#include <cmath>

#include "envs/avoiding/avoiding_settings.h"

namespace hcp::envs::avoiding {

struct ControllerGains {
  double mass = 1.0;         ///< kg, of the rod body
  double kp = 0.0;           ///< N/m, position gain (MuJoCo position actuator kp)
  double kd = 0.0;           ///< N s/m, velocity gain (MuJoCo joint damping)
  double force_limit = 0.0;  ///< N per axis; 0 = unlimited
};

inline ControllerGains controller_gains(const ControllerSettings& s) {
  ControllerGains g;
  const double w = 2.0 * M_PI * s.frequency_hz;  // rad/s
  g.kp = g.mass * w * w;
  g.kd = 2.0 * s.damping_ratio * g.mass * w;
  g.force_limit = g.mass * s.max_accel;
  return g;
}

}  // namespace hcp::envs::avoiding
