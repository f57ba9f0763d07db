#include "envs/avoiding/avoiding_render.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <string>

#include "envs/avoiding/avoiding_geometry.h"
#include "hcp/core/error.h"
#include "hcp/task/image_rows.h"

namespace hcp::envs::avoiding {
namespace {

// The world window (m) and the fixed-point precision of OpenCV's anti-aliased drawing.
constexpr double kViewXMin = 0.10, kViewYMin = -0.34, kViewSpan = 0.80;
constexpr int kShift = 4;  // 1/16 px
constexpr double kSub = 1 << kShift;

// Colours are given in RGB order: the Mat is RGB throughout (task::Image is RGB).
const cv::Scalar kBackground(246, 246, 242);
const cv::Scalar kCylinderFill(214, 62, 54);
const cv::Scalar kCylinderEdge(120, 24, 20);
const cv::Scalar kFinish(60, 170, 80);
const cv::Scalar kTrace(30, 100, 210);
const cv::Scalar kRod(40, 40, 40);
const cv::Scalar kCommand(245, 140, 20);
const cv::Scalar kRowLine(215, 215, 210);

struct Canvas {
  cv::Mat mat;
  double scale = 1.0;  // px per m

  explicit Canvas(int size) : mat(size, size, CV_8UC3, kBackground), scale(size / kViewSpan) {}

  // World (m) to fixed-point pixel coordinates; y grows upwards in the picture.
  cv::Point px(task::Point2 p) const {
    return {static_cast<int>(std::lround((p.x - kViewXMin) * scale * kSub)),
            static_cast<int>(std::lround((mat.rows - (p.y - kViewYMin) * scale) * kSub))};
  }
  int len(double metres) const { return static_cast<int>(std::lround(metres * scale * kSub)); }
  int thickness(double fraction) const {
    return std::max(1, static_cast<int>(std::lround(fraction * mat.rows)));
  }

  void polyline(const task::Path2& path, const cv::Scalar& colour, int thick) {
    if (path.size() < 2) return;
    std::vector<cv::Point> points;
    points.reserve(path.size());
    for (const auto& p : path) points.push_back(px(p));
    cv::polylines(mat, points, false, colour, thick, cv::LINE_AA, kShift);
  }

  task::Image image() const { return task::image_from_rows(mat.cols, mat.rows, mat.data, mat.step); }
};

void check_size(int size_px) {
  if (size_px < 16 || size_px > 8192) {
    throw Error("avoiding render: image size " + std::to_string(size_px) +
                " px is outside 16..8192");
  }
}

void draw_scene(Canvas& canvas) {
  // Faint guides at the three rows, the finish line, the start.
  for (const Row& row : kRows) {
    cv::line(canvas.mat, canvas.px({kViewXMin, row.y}), canvas.px({kViewXMin + kViewSpan, row.y}),
             kRowLine, 1, cv::LINE_AA, kShift);
  }
  cv::line(canvas.mat, canvas.px({kViewXMin, kFinishY}),
           canvas.px({kViewXMin + kViewSpan, kFinishY}), kFinish, canvas.thickness(0.008),
           cv::LINE_AA, kShift);
  cv::circle(canvas.mat, canvas.px(kStart), canvas.len(0.008), kFinish, canvas.thickness(0.004),
             cv::LINE_AA, kShift);
}

void draw_cylinders(Canvas& canvas) {
  for (const Cylinder& c : kCylinders) {
    cv::circle(canvas.mat, canvas.px({c.x, c.y}), canvas.len(c.radius), kCylinderFill, cv::FILLED,
               cv::LINE_AA, kShift);
    cv::circle(canvas.mat, canvas.px({c.x, c.y}), canvas.len(c.radius), kCylinderEdge,
               canvas.thickness(0.003), cv::LINE_AA, kShift);
  }
}

cv::Scalar scalar(const std::array<std::uint8_t, 3>& rgb) {
  return {double(rgb[0]), double(rgb[1]), double(rgb[2])};
}

}  // namespace

std::array<std::uint8_t, 3> mode_colour(int group) {
  if (group < 0 || group >= kNumModes) return {150, 150, 150};
  // Hues 15 degrees apart; neighbours alternate between a bright and a deep shade, so that the
  // modes that differ only in row 3 (consecutive ids) stay apart.
  const double hue = group * 15.0;
  const double value = group % 2 == 0 ? 0.92 : 0.62;
  const double saturation = group % 2 == 0 ? 0.78 : 0.95;
  const double c = value * saturation;
  const double h = hue / 60.0;
  const double x = c * (1.0 - std::fabs(std::fmod(h, 2.0) - 1.0));
  double r = 0, g = 0, b = 0;
  switch (static_cast<int>(h)) {
    case 0: r = c; g = x; break;
    case 1: r = x; g = c; break;
    case 2: g = c; b = x; break;
    case 3: g = x; b = c; break;
    case 4: r = x; b = c; break;
    default: r = c; b = x; break;
  }
  const double m = value - c;
  auto byte = [&](double v) { return static_cast<std::uint8_t>(std::lround((v + m) * 255.0)); };
  return {byte(r), byte(g), byte(b)};
}

task::Image render_scene(const SceneDrawing& drawing, int size_px) {
  check_size(size_px);
  Canvas canvas(size_px);
  draw_scene(canvas);
  draw_cylinders(canvas);
  canvas.polyline(drawing.trace, kTrace, canvas.thickness(0.006));
  if (drawing.commanded) {
    const cv::Point p = canvas.px(*drawing.commanded);
    const int arm = canvas.len(0.012);
    const int t = canvas.thickness(0.004);
    cv::line(canvas.mat, p - cv::Point(arm, 0), p + cv::Point(arm, 0), kCommand, t, cv::LINE_AA, kShift);
    cv::line(canvas.mat, p - cv::Point(0, arm), p + cv::Point(0, arm), kCommand, t, cv::LINE_AA, kShift);
  }
  if (drawing.measured) {
    cv::circle(canvas.mat, canvas.px(*drawing.measured), std::max(canvas.len(kRodRadius), int(2 * kSub)),
               kRod, cv::FILLED, cv::LINE_AA, kShift);
  }
  return canvas.image();
}

task::Image render_avoiding_paths(const std::vector<task::Path2>& paths,
                                 const std::vector<int>& groups, int size_px) {
  check_size(size_px);
  if (!groups.empty() && groups.size() != paths.size()) {
    throw Error("avoiding render: " + std::to_string(paths.size()) + " paths but " +
                std::to_string(groups.size()) + " groups");
  }
  Canvas canvas(size_px);
  draw_scene(canvas);
  draw_cylinders(canvas);  // below the paths, so that a path through a cylinder shows
  const int thick = canvas.thickness(0.0035);
  for (size_t i = 0; i < paths.size(); ++i) {
    canvas.polyline(paths[i], scalar(mode_colour(groups.empty() ? -1 : groups[i])), thick);
  }
  return canvas.image();
}

}  // namespace hcp::envs::avoiding
