// The Avoiding scene of D3IL (gym_avoiding/envs/objects/avoiding_objects.py and avoiding.py;
// docs/envs_avoiding.md, "Scene"): every number here is D3IL's, in metres, in the world frame
// seen from above (x, y).
//
//   start (0.525, -0.28)                                finish line y = 0.35
//   row 1, y = -0.10:  one cylinder   x = 0.500            radius 0.030
//   row 2, y =  0.08:  two cylinders  x = 0.425, 0.575     radius 0.025
//   row 3, y =  0.26:  three          x = 0.350, 0.500, 0.650  radius 0.025
//
// D3IL builds the rows from mid x 0.5, obstacle offset 0.075 and level distance 0.18.
// No MuJoCo here: the geometry is shared by the scene, the labeller, the expert and the renderer.
#pragma once

#include <array>
#include <cmath>
#include <limits>

#include "hcp/task/env.h"

namespace hcp::envs::avoiding {

/// Radius of the vertical rod that is the end effector (m).
inline constexpr double kRodRadius = 0.01;
/// Where every episode starts (m); D3IL's init_end_eff_pos[:2].
inline constexpr task::Point2 kStart{0.525, -0.28};
/// An episode succeeds once the measured position's y exceeds this (m); D3IL's goal_ypos.
inline constexpr double kFinishY = 0.35;

/// One static obstacle: a vertical cylinder (MuJoCo size = [radius, half height]).
struct Cylinder {
  const char* name;    ///< D3IL's geom name
  double x, y;         ///< centre (m)
  double radius;       ///< m
  double half_height;  ///< m, along z (D3IL's size[1])
};

inline constexpr std::array<Cylinder, 6> kCylinders{{
    {"l1_obs", 0.500, -0.10, 0.030, 0.07},
    {"l2_top_obs", 0.425, 0.08, 0.025, 0.10},
    {"l2_bottom_obs", 0.575, 0.08, 0.025, 0.10},
    {"l3_top_obs", 0.350, 0.26, 0.025, 0.10},
    {"l3_mid_obs", 0.500, 0.26, 0.025, 0.10},
    {"l3_bottom_obs", 0.650, 0.26, 0.025, 0.10},
}};

/// The rows of obstacles as the mode labeller sees them (D3IL's check_mode): the row's y, the
/// x boundaries between its gaps (gap k is left of splits[k]), and how the crossing is detected.
struct Row {
  double y;                    ///< m
  std::array<double, 3> splits;  ///< m, the first num_splits are used, ascending
  int num_splits;
  int num_choices() const { return num_splits + 1; }
};

inline constexpr std::array<Row, 3> kRows{{
    {-0.10, {0.500, 0.0, 0.0}, 1},    // passed left or right of the single cylinder
    {0.08, {0.425, 0.575, 0.0}, 2},   // left of, between or right of the two cylinders
    {0.26, {0.350, 0.500, 0.650}, 3}, // one of the four gaps around the three cylinders
}};

/// Rows 1 and 2 are decided at the first position within this distance of the row's y (m);
/// row 3 at the first position with y >= its y (D3IL's check_mode).
inline constexpr double kRowWindow = 0.03;

/// The commanded position is kept inside this box (m), so that no action sequence can send the
/// rod away from the scene (D3IL's arm is bounded by its reach instead).
inline constexpr task::Point2 kWorkspaceMin{0.10, -0.40};
inline constexpr task::Point2 kWorkspaceMax{0.90, 0.60};

/// 2 x 3 x 4 solution families.
inline constexpr int kNumModes = 24;

/// Distance from a rod at `p` to the surface of the nearest cylinder, minus the rod radius (m):
/// negative when the rod overlaps a cylinder. Analytic (the MuJoCo contacts are the authority in
/// the env; this is for planning and tests).
inline double clearance(task::Point2 p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Cylinder& c : kCylinders) {
    best = std::min(best, std::hypot(p.x - c.x, p.y - c.y) - c.radius - kRodRadius);
  }
  return best;
}

}  // namespace hcp::envs::avoiding
