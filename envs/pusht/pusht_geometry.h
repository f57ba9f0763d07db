// Push-T's geometry (docs/envs_pusht.md, "Scene"; Diffusion Policy's env/pusht/pusht_env.py): the
// workspace, the T block in its local frame, poses, and the exact area of overlap that the
// coverage metric needs. Plain doubles, no Box2D and no OpenCV, so the metric and the mode
// labeller are testable alone.
//
// World coordinates are pixels of the 512 x 512 workspace, x to the right and y downwards (the
// rendered image's axes, as in DP, whose pygame canvas has positive_y_is_up = False). A pose
// (x, y, angle) places the block's local frame: world = (x, y) + R(angle) * local.
#pragma once

#include <array>
#include <vector>

#include "hcp/task/env.h"

namespace hcp::envs::pusht {

using task::Point2;

constexpr double kPi = 3.14159265358979323846;
constexpr double kWorkspaceSize = 512.0;  ///< px, side of the square workspace
constexpr double kAgentRadius = 15.0;     ///< px, the circular agent
constexpr double kWallLow = 5.0;          ///< px, the walls are the segments at 5 and 506 ...
constexpr double kWallHigh = 506.0;
constexpr double kWallRadius = 2.0;  ///< ... with radius 2

/// The block's pose: its local origin in the world (px) and its rotation (rad).
struct Pose2 {
  double x = 0.0;
  double y = 0.0;
  double angle = 0.0;
};

/// DP's goal pose (256, 256, pi/4).
Pose2 goal_pose();

/// A simple polygon, vertices in order.
using Polygon = std::vector<Point2>;

/// The T in its local frame as two convex parts with disjoint interiors: the bar
/// (-60,30),(60,30),(60,0),(-60,0) and the stem (-15,30),(-15,120),(15,120),(15,30)
/// (DP's add_tee with scale 30, length 4).
const std::array<Polygon, 2>& tee_parts_local();
/// The T's outline in its local frame, 8 vertices.
const Polygon& tee_outline_local();
/// The centre of mass in the local frame, (0, 45): the mean of the parts' centroids, as DP sets
/// center_of_gravity; the block rotates about it.
Point2 tee_centre_of_mass();
/// Area of the T, 6300 px^2.
double tee_area();
/// The block's rotational inertia about its centre of mass: DP's add_tee sums twice
/// pymunk.moment_for_poly(1, bar) (its second call passes the bar again), 2 * 1275 = 2550.
double tee_inertia();

Point2 to_world(const Pose2& pose, Point2 local);
Point2 to_local(const Pose2& pose, Point2 world);
Polygon to_world(const Pose2& pose, const Polygon& local);

/// Signed area (shoelace): positive when the vertices turn counter-clockwise in a y-up frame.
double signed_area(const Polygon& polygon);
/// The intersection of two convex polygons (Sutherland-Hodgman); empty when they do not meet.
Polygon clip_convex(const Polygon& subject, const Polygon& clip);
/// Area of the intersection of the T at `a` and the T at `b`: the sum over the four pairs of
/// convex parts, exact up to rounding.
double tee_overlap_area(const Pose2& a, const Pose2& b);
/// area(goal T intersect block T) / area(goal T), in [0, 1].
double coverage(const Pose2& block, const Pose2& goal);

/// The 9 keypoints of the keypoint observation in the local frame: Diffusion Policy's 9, as its
/// recorded keypoints place them (measured from DP's dataset, docs/envs_pusht.md).
const std::array<Point2, 9>& keypoints_local();

/// The angle in [0, 2 pi), as DP's state observation reports it.
double wrap_angle_positive(double angle);
/// The angle in (-pi, pi].
double wrap_angle(double angle);

}  // namespace hcp::envs::pusht
