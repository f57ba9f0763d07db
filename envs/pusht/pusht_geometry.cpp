#include "envs/pusht/pusht_geometry.h"

#include <algorithm>
#include <cmath>

namespace hcp::envs::pusht {
namespace {

// Counter-clockwise copy (positive signed area), which clip_convex expects.
Polygon counter_clockwise(Polygon p) {
  if (signed_area(p) < 0) std::reverse(p.begin(), p.end());
  return p;
}

double cross(Point2 o, Point2 a, Point2 b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

// Where segment p->q crosses the line through a->b.
Point2 line_intersection(Point2 p, Point2 q, Point2 a, Point2 b) {
  const double dp = cross(a, b, p);
  const double dq = cross(a, b, q);
  const double t = dp / (dp - dq);
  return {p.x + t * (q.x - p.x), p.y + t * (q.y - p.y)};
}

}  // namespace

Pose2 goal_pose() { return {256.0, 256.0, kPi / 4.0}; }

const std::array<Polygon, 2>& tee_parts_local() {
  static const std::array<Polygon, 2> parts{Polygon{{-60, 30}, {60, 30}, {60, 0}, {-60, 0}},
                                            Polygon{{-15, 30}, {-15, 120}, {15, 120}, {15, 30}}};
  return parts;
}

const Polygon& tee_outline_local() {
  static const Polygon outline{{-60, 0},  {60, 0},    {60, 30},  {15, 30},
                               {15, 120}, {-15, 120}, {-15, 30}, {-60, 30}};
  return outline;
}

Point2 tee_centre_of_mass() { return {0.0, 45.0}; }

double tee_area() { return 120.0 * 30.0 + 30.0 * 90.0; }

double tee_inertia() { return 2.0 * (120.0 * 120.0 + 30.0 * 30.0) / 12.0; }

Point2 to_world(const Pose2& pose, Point2 local) {
  const double c = std::cos(pose.angle), s = std::sin(pose.angle);
  return {pose.x + c * local.x - s * local.y, pose.y + s * local.x + c * local.y};
}

Point2 to_local(const Pose2& pose, Point2 world) {
  const double c = std::cos(pose.angle), s = std::sin(pose.angle);
  const double dx = world.x - pose.x, dy = world.y - pose.y;
  return {c * dx + s * dy, -s * dx + c * dy};
}

Polygon to_world(const Pose2& pose, const Polygon& local) {
  Polygon out;
  out.reserve(local.size());
  for (const Point2& p : local) out.push_back(to_world(pose, p));
  return out;
}

double signed_area(const Polygon& polygon) {
  double twice = 0.0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Point2& a = polygon[i];
    const Point2& b = polygon[(i + 1) % polygon.size()];
    twice += a.x * b.y - b.x * a.y;
  }
  return 0.5 * twice;
}

Polygon clip_convex(const Polygon& subject_in, const Polygon& clip_in) {
  Polygon output = counter_clockwise(subject_in);
  const Polygon clip = counter_clockwise(clip_in);
  for (size_t e = 0; e < clip.size() && !output.empty(); ++e) {
    const Point2 a = clip[e];
    const Point2 b = clip[(e + 1) % clip.size()];
    const Polygon input = std::move(output);
    output.clear();
    for (size_t i = 0; i < input.size(); ++i) {
      const Point2 p = input[i];
      const Point2 q = input[(i + 1) % input.size()];
      const bool p_in = cross(a, b, p) >= 0;
      const bool q_in = cross(a, b, q) >= 0;
      if (p_in) output.push_back(p);
      if (p_in != q_in) output.push_back(line_intersection(p, q, a, b));
    }
  }
  if (output.size() < 3) output.clear();
  return output;
}

double tee_overlap_area(const Pose2& a, const Pose2& b) {
  double area = 0.0;
  for (const Polygon& pa : tee_parts_local()) {
    const Polygon wa = to_world(a, pa);
    for (const Polygon& pb : tee_parts_local()) {
      area += std::abs(signed_area(clip_convex(wa, to_world(b, pb))));
    }
  }
  return area;
}

double coverage(const Pose2& block, const Pose2& goal) {
  return std::clamp(tee_overlap_area(block, goal) / tee_area(), 0.0, 1.0);
}

const std::array<Point2, 9>& keypoints_local() {
  // DP's 9 keypoints in the local frame, measured from its dataset (docs/envs_pusht.md,
  // "Keypoints"): R(-angle) (keypoint - position) over the 12673 frames of
  // pusht_cchi_v7_replay.zarr where the block is at rest, averaged; every such frame lies
  // within 2.2e-5 px of these points.
  static const std::array<Point2, 9> points{{{9.2698, 90.0410},
                                             {-60.9835, -1.1867},
                                             {60.9128, -1.3934},
                                             {-0.2705, 25.5436},
                                             {-14.0649, 122.8159},
                                             {39.0027, 32.8574},
                                             {-39.9664, 32.7297},
                                             {-16.8243, 62.8632},
                                             {23.5415, -1.7003}}};
  return points;
}

double wrap_angle_positive(double angle) {
  double a = std::fmod(angle, 2.0 * kPi);
  if (a < 0) a += 2.0 * kPi;
  if (a >= 2.0 * kPi) a = 0.0;
  return a;
}

double wrap_angle(double angle) {
  double a = wrap_angle_positive(angle);
  if (a > kPi) a -= 2.0 * kPi;
  return a;
}

}  // namespace hcp::envs::pusht
