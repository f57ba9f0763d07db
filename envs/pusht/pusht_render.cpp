#include "envs/pusht/pusht_render.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "hcp/core/error.h"
#include "hcp/task/image_rows.h"

namespace hcp::envs::pusht {
namespace {

constexpr int kShift = 4;  // fixed-point bits of OpenCV's anti-aliased drawing: 1/16 px
constexpr double kSub = 1 << kShift;
constexpr int kSupersample = 4;
constexpr int kDirectSize = 256;  // from this size up, draw directly

// Colours in RGB order (the Mat is RGB, task::Image is RGB): pygame's named colours DP uses.
const cv::Scalar kBackground(255, 255, 255);
const cv::Scalar kWall(211, 211, 211);        // LightGray
const cv::Scalar kGoal(144, 238, 144);        // LightGreen
const cv::Scalar kBlock(119, 136, 153);       // LightSlateGray
const cv::Scalar kAgent(65, 105, 225);        // RoyalBlue
const cv::Scalar kTrace(255, 140, 0);

struct Canvas {
  cv::Mat mat;
  double scale;  // px of the picture per px of the workspace

  explicit Canvas(int size) : mat(size, size, CV_8UC3, kBackground), scale(size / kWorkspaceSize) {}

  cv::Point px(Point2 p) const {
    return {static_cast<int>(std::lround(p.x * scale * kSub)),
            static_cast<int>(std::lround(p.y * scale * kSub))};
  }
  int len(double workspace_px) const {
    return static_cast<int>(std::lround(workspace_px * scale * kSub));
  }
  int thickness(double workspace_px) const {
    return std::max(1, static_cast<int>(std::lround(workspace_px * scale)));
  }

  void tee(const Pose2& pose, const cv::Scalar& colour) {
    for (const Polygon& part : tee_parts_local()) {
      std::vector<cv::Point> points;
      for (const Point2& p : to_world(pose, part)) points.push_back(px(p));
      cv::fillConvexPoly(mat, points, colour, cv::LINE_AA, kShift);
    }
  }

  void walls() {
    const int t = thickness(2 * kWallRadius);
    const Point2 corners[4] = {{kWallLow, kWallLow}, {kWallHigh, kWallLow},
                               {kWallHigh, kWallHigh}, {kWallLow, kWallHigh}};
    for (int i = 0; i < 4; ++i) {
      cv::line(mat, px(corners[i]), px(corners[(i + 1) % 4]), kWall, t, cv::LINE_AA, kShift);
    }
  }

  void polyline(const task::Path2& path, const cv::Scalar& colour, int thick) {
    if (path.size() < 2) return;
    std::vector<cv::Point> points;
    points.reserve(path.size());
    for (const Point2& p : path) points.push_back(px(p));
    cv::polylines(mat, points, false, colour, thick, cv::LINE_AA, kShift);
  }
};

cv::Mat draw(const SceneDrawing& d, int size_px) {
  HCP_CHECK(size_px >= 8, "pusht: render size " << size_px << " px is too small");
  const int canvas_size = size_px < kDirectSize ? size_px * kSupersample : size_px;
  Canvas c(canvas_size);
  c.walls();
  c.tee(d.goal, kGoal);
  c.tee(d.block, kBlock);
  c.polyline(d.trace, kTrace, c.thickness(2.0));
  cv::circle(c.mat, c.px(d.agent), c.len(kAgentRadius), kAgent, cv::FILLED, cv::LINE_AA, kShift);
  if (canvas_size == size_px) return c.mat;
  cv::Mat small;
  cv::resize(c.mat, small, cv::Size(size_px, size_px), 0, 0, cv::INTER_AREA);
  return small;
}

task::Image to_image(const cv::Mat& mat) {
  return task::image_from_rows(mat.cols, mat.rows, mat.data, mat.step);
}

}  // namespace

task::Image render_scene(const SceneDrawing& drawing, int size_px) {
  return to_image(draw(drawing, size_px));
}

void render_observation(const SceneDrawing& drawing, int size_px, std::vector<float>& out) {
  const cv::Mat mat = draw(drawing, size_px);
  const size_t plane = static_cast<size_t>(size_px) * size_px;
  out.resize(3 * plane);
  for (int r = 0; r < size_px; ++r) {
    const std::uint8_t* row = mat.ptr<std::uint8_t>(r);
    for (int col = 0; col < size_px; ++col) {
      const size_t i = static_cast<size_t>(r) * size_px + col;
      for (int ch = 0; ch < 3; ++ch) out[ch * plane + i] = row[3 * col + ch] / 255.0f;
    }
  }
}

std::array<std::uint8_t, 3> mode_colour(int group) {
  if (group == 0) return {214, 39, 40};   // red: counter-clockwise
  if (group == 1) return {31, 119, 180};  // blue: clockwise
  return {150, 150, 150};
}

task::Image render_pusht_paths(const std::vector<task::Path2>& paths, const std::vector<int>& groups,
                              int size_px) {
  HCP_CHECK(groups.empty() || groups.size() == paths.size(),
            "pusht: " << groups.size() << " groups for " << paths.size() << " paths");
  Canvas c(size_px);
  c.walls();
  c.tee(goal_pose(), kGoal);
  const int thick = std::max(1, size_px / 400);
  for (size_t i = 0; i < paths.size(); ++i) {
    const auto rgb = mode_colour(groups.empty() ? -1 : groups[i]);
    c.polyline(paths[i], cv::Scalar(rgb[0], rgb[1], rgb[2]), thick);
    if (!paths[i].empty()) {
      cv::circle(c.mat, c.px(paths[i].front()), c.len(4.0), cv::Scalar(rgb[0], rgb[1], rgb[2]),
                 cv::FILLED, cv::LINE_AA, kShift);
    }
  }
  return to_image(c.mat);
}

}  // namespace hcp::envs::pusht
