#include "hcp/eval/line_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "hcp/core/error.h"

namespace hcp::eval {
namespace {

// The image is drawn in RGB channel order (we never hand it to OpenCV's BGR I/O here), so every
// cv::Scalar below is (R, G, B).
const cv::Scalar kBackground(255, 255, 255);
const cv::Scalar kText(40, 40, 40);
const cv::Scalar kFrame(90, 90, 90);
const cv::Scalar kGrid(225, 225, 225);
const cv::Scalar kMinorGrid(242, 242, 242);
const cv::Scalar kLegendBorder(190, 190, 190);

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kTickScale = 0.45;  // tick labels
constexpr double kLabelScale = 0.5;  // axis labels and legend
constexpr double kTitleScale = 0.65;
constexpr int kShift = 3;  // sub-pixel bits for anti-aliased lines and markers
constexpr double kSubPixel = 1 << kShift;
constexpr int kInset = 10;  // pixels between the frame and the outermost data point

// ---- ticks --------------------------------------------------------------------------------------

/// A 1-2-5 step giving about `target` intervals over `range`.
double nice_step(double range, int target) {
  const double raw = range / std::max(1, target);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double fraction = raw / magnitude;
  const double nice = fraction <= 1.0 ? 1.0 : fraction <= 2.0 ? 2.0 : fraction <= 5.0 ? 5.0 : 10.0;
  return nice * magnitude;
}

std::string format_tick(double value, double step) {
  if (std::abs(value) < step * 1e-6) value = 0.0;  // no "-0" or "1e-17"
  char buffer[32];
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  if (decimals > 4 || std::abs(value) >= 1e7) {
    std::snprintf(buffer, sizeof buffer, "%g", value);
  } else {
    std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  }
  return buffer;
}

/// A log-axis tick 10^v as "0.05", "100", or "1e-6" / "5e-7" when far from 1.
std::string format_log_tick(double exponent_value) {
  char buffer[32];
  const int exponent = static_cast<int>(std::floor(exponent_value + 1e-9));
  const double mantissa = std::pow(10.0, exponent_value - exponent);
  if (exponent >= -4 && exponent <= 5) {
    std::snprintf(buffer, sizeof buffer, "%g", std::pow(10.0, exponent_value));
  } else if (std::abs(mantissa - 1.0) < 1e-6) {
    std::snprintf(buffer, sizeof buffer, "1e%d", exponent);
  } else {
    std::snprintf(buffer, sizeof buffer, "%.0fe%d", mantissa, exponent);
  }
  return buffer;
}

/// One axis: the data range mapped onto the plot area (in log10 units on a log axis), its
/// labelled ticks and its unlabelled minor grid lines.
struct Axis {
  double lo = 0.0, hi = 1.0;
  std::vector<double> ticks;
  std::vector<std::string> labels;
  std::vector<double> minor;

  double fraction(double v) const { return (v - lo) / (hi - lo); }
};

/// A linear axis spanning `values` (finite) with 1-2-5 ticks inside that span.
Axis linear_axis(const std::vector<double>& values, int target) {
  Axis axis;
  double lo = 0.0, hi = 1.0;
  if (!values.empty()) {
    lo = *std::min_element(values.begin(), values.end());
    hi = *std::max_element(values.begin(), values.end());
  }
  if (hi - lo <= std::abs(hi) * 1e-12) {  // constant data: pad around the value
    const double pad = lo == 0.0 ? 1.0 : std::abs(lo) * 0.1;
    lo -= pad;
    hi += pad;
  }
  const double step = nice_step(hi - lo, target);
  axis.lo = lo;
  axis.hi = hi;
  for (double k = std::ceil(lo / step - 1e-9); k * step <= hi + step * 1e-9; k += 1.0) {
    axis.ticks.push_back(k * step);
    axis.labels.push_back(format_tick(k * step, step));
  }
  return axis;
}

/// A log10 axis over `log_values` (log10 of the positive data). Over at most two decades the
/// ticks are 1-2-5 times the decades, else the decades themselves (every k-th when there are
/// many); the range is extended to the nearest tick either side. Minor grid lines at 2..9 times
/// the decades (where not a tick) while the range spans at most six decades.
Axis log_axis(const std::vector<double>& log_values, int target) {
  Axis axis;
  double lo = 0.0, hi = 1.0;
  if (!log_values.empty()) {
    lo = *std::min_element(log_values.begin(), log_values.end());
    hi = *std::max_element(log_values.begin(), log_values.end());
  }
  constexpr double kEps = 1e-9;
  const bool fine = hi - lo <= 2.0;
  // Decade ticks: every k-th decade, about `target` of them. Candidates reach one tick beyond
  // the data on either side.
  const int every =
      fine ? 1
           : std::max(1, static_cast<int>(std::ceil((std::ceil(hi - kEps) - std::floor(lo + kEps)) /
                                                    static_cast<double>(target))));
  const int first_decade = static_cast<int>(std::floor(lo + kEps)) - every;
  const int last_decade = static_cast<int>(std::ceil(hi - kEps)) + every;
  std::vector<double> candidates;
  for (int d = first_decade; d <= last_decade; ++d) {
    if (fine) {
      for (const int m : {1, 2, 5}) candidates.push_back(d + std::log10(static_cast<double>(m)));
    } else if (d % every == 0) {
      candidates.push_back(d);
    }
  }
  // The range: from the last candidate at or below the data to the first at or above it, and at
  // least two ticks wide (constant data).
  size_t a = 0, b = candidates.size() - 1;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (candidates[i] <= lo + kEps) a = i;
  }
  for (size_t i = candidates.size(); i-- > 0;) {
    if (candidates[i] >= hi - kEps) b = i;
  }
  if (b <= a) {
    a = a > 0 ? a - 1 : a;
    b = std::min(candidates.size() - 1, a + 2);
  }
  axis.lo = candidates[a];
  axis.hi = candidates[b];
  for (size_t i = a; i <= b; ++i) {
    axis.ticks.push_back(candidates[i]);
    axis.labels.push_back(format_log_tick(candidates[i]));
  }
  if (axis.hi - axis.lo <= 6.0 + kEps) {
    for (int d = static_cast<int>(std::floor(axis.lo)); d < axis.hi; ++d) {
      for (int m = 2; m <= 9; ++m) {
        const double v = d + std::log10(static_cast<double>(m));
        if (v <= axis.lo || v >= axis.hi || (fine && (m == 2 || m == 5))) continue;
        axis.minor.push_back(v);
      }
    }
  }
  return axis;
}

// ---- text ---------------------------------------------------------------------------------------

cv::Size text_size(const std::string& text, double scale, int thickness = 1) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, scale, thickness, &baseline);
}

/// Draws `text` with its left end at x and its vertical centre at y.
void put_text(cv::Mat& image, const std::string& text, int x, int y, double scale,
              int thickness = 1, const cv::Scalar& colour = kText) {
  const cv::Size size = text_size(text, scale, thickness);
  cv::putText(image, text, cv::Point(x, y + size.height / 2), kFont, scale, colour, thickness,
              cv::LINE_AA);
}

/// Draws `text` rotated by 90 degrees (reading bottom to top) centred on (cx, cy).
void put_vertical_text(cv::Mat& image, const std::string& text, int cx, int cy, double scale) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, 1, &baseline);
  cv::Mat strip(size.height + baseline + 4, size.width + 4, image.type(), kBackground);
  cv::putText(strip, text, cv::Point(2, size.height + 2), kFont, scale, kText, 1, cv::LINE_AA);
  cv::Mat rotated;
  cv::rotate(strip, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  // Clip the pasted rectangle to the image.
  cv::Rect target(cx - rotated.cols / 2, cy - rotated.rows / 2, rotated.cols, rotated.rows);
  const cv::Rect visible = target & cv::Rect(0, 0, image.cols, image.rows);
  if (visible.area() == 0) return;
  rotated(cv::Rect(visible.x - target.x, visible.y - target.y, visible.width, visible.height))
      .copyTo(image(visible));
}

// ---- series -------------------------------------------------------------------------------------

cv::Scalar colour_of(std::size_t index) {
  const auto rgb = series_colour(index);
  return cv::Scalar(rgb[0], rgb[1], rgb[2]);
}

cv::Point fixed_point(const cv::Point2d& p) {
  return cv::Point(static_cast<int>(std::lround(p.x * kSubPixel)),
                   static_cast<int>(std::lround(p.y * kSubPixel)));
}

void draw_segment(cv::Mat& image, const cv::Point2d& a, const cv::Point2d& b,
                  const cv::Scalar& colour) {
  cv::line(image, fixed_point(a), fixed_point(b), colour, 2, cv::LINE_AA, kShift);
}

/// A dashed polyline (10 px dash, 6 px gap); the dash pattern continues across vertices.
void draw_dashed(cv::Mat& image, const std::vector<cv::Point2d>& points, const cv::Scalar& colour) {
  constexpr double kDash = 10.0, kGap = 6.0;
  double phase = 0.0;  // distance already covered within the current dash + gap period
  for (size_t i = 1; i < points.size(); ++i) {
    const cv::Point2d a = points[i - 1], delta = points[i] - points[i - 1];
    const double length = std::hypot(delta.x, delta.y);
    double s = 0.0;
    while (s < length) {
      const bool in_dash = phase < kDash;
      const double left_in_state = in_dash ? kDash - phase : kDash + kGap - phase;
      const double run = std::min(left_in_state, length - s);
      if (in_dash)
        draw_segment(image, a + delta * (s / length), a + delta * ((s + run) / length), colour);
      s += run;
      phase = std::fmod(phase + run, kDash + kGap);
    }
  }
}

/// Round markers for the left axis, squares for the right one.
void draw_marker(cv::Mat& image, const cv::Point2d& p, const cv::Scalar& colour, int axis) {
  if (axis == 0) {
    cv::circle(image, fixed_point(p), static_cast<int>(4 * kSubPixel), colour, cv::FILLED,
               cv::LINE_AA, kShift);
  } else {
    constexpr double r = 3.5;
    const cv::Point corners[4] = {
        fixed_point(p + cv::Point2d(-r, -r)), fixed_point(p + cv::Point2d(r, -r)),
        fixed_point(p + cv::Point2d(r, r)), fixed_point(p + cv::Point2d(-r, r))};
    cv::fillConvexPoly(image, corners, 4, colour, cv::LINE_AA, kShift);
  }
}

/// Whether point i of a series is drawn: finite x and y, and y > 0 on a log axis.
bool usable(const PlotSeries& s, size_t i, bool log_scale) {
  return std::isfinite(s.x[i]) && std::isfinite(s.y[i]) && (!log_scale || s.y[i] > 0.0);
}

// ---- the plot -----------------------------------------------------------------------------------

/// The axes of a line plot and its plot area, the rectangle inside the frame (in pixels).
struct LinePlotFrame {
  bool has_right_axis = false;
  Axis x_axis, left_axis, right_axis;
  int left = 0, right = 0, top = 0, bottom = 0;
  int label_height = 0, tick_height = 0;

  // Data -> pixel, keeping kInset pixels between the frame and the extreme points.
  double px(double x) const {
    return left + kInset + x_axis.fraction(x) * (right - left - 2 * kInset);
  }
  double py(const Axis& axis, double y) const {
    return bottom - kInset - axis.fraction(y) * (bottom - top - 2 * kInset);
  }
};

/// Refuses a plot too small to draw or with a malformed series; whether a series uses the right
/// axis.
bool check_line_plot(const LinePlot& plot) {
  if (plot.width < 160 || plot.height < 120) {
    throw Error("line plot '" + plot.title + "': size " + std::to_string(plot.width) + " x " +
                std::to_string(plot.height) + " is too small (at least 160 x 120)");
  }
  bool has_right_axis = false;
  for (const PlotSeries& s : plot.series) {
    if (s.x.size() != s.y.size()) {
      throw Error("line plot '" + plot.title + "': series '" + s.label + "' has " +
                  std::to_string(s.x.size()) + " x values but " + std::to_string(s.y.size()) +
                  " y values");
    }
    if (s.axis != 0 && s.axis != 1) {
      throw Error("line plot '" + plot.title + "': series '" + s.label + "' has axis " +
                  std::to_string(s.axis) + " (0 = left, 1 = right)");
    }
    has_right_axis = has_right_axis || s.axis == 1;
  }
  return has_right_axis;
}

/// Sets the frame's three axes from the plot's drawable points.
void set_line_plot_axes(const LinePlot& plot, LinePlotFrame& frame) {
  // Axis ranges from the drawable points; the left axis in log10 units when log_y.
  std::vector<double> xs, left_ys, right_ys;
  for (const PlotSeries& s : plot.series) {
    const bool log_scale = plot.log_y && s.axis == 0;
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!usable(s, i, log_scale)) continue;
      xs.push_back(s.x[i]);
      if (s.axis == 0) {
        left_ys.push_back(log_scale ? std::log10(s.y[i]) : s.y[i]);
      } else {
        right_ys.push_back(s.y[i]);
      }
    }
  }
  // About one x tick per 110 pixels and one y tick per 75.
  const int x_target = std::max(2, plot.width / 110);
  const int y_target = std::max(2, plot.height / 75);
  frame.x_axis = linear_axis(xs, x_target);
  frame.left_axis = plot.log_y ? log_axis(left_ys, y_target) : linear_axis(left_ys, y_target);
  frame.right_axis = linear_axis(right_ys, y_target);
}

/// The width of an axis's widest tick label.
int widest_tick_label(const Axis& axis) {
  int w = 0;
  for (const std::string& label : axis.labels) w = std::max(w, text_size(label, kTickScale).width);
  return w;
}

/// The axes and the plot area of `plot`; refuses a size that leaves no room for the plot area.
LinePlotFrame line_plot_frame(const LinePlot& plot) {
  LinePlotFrame f;
  f.has_right_axis = check_line_plot(plot);
  set_line_plot_axes(plot, f);

  // Margins from what is written around the plot area.
  f.label_height = text_size("Ag", kLabelScale).height;
  f.tick_height = text_size("0", kTickScale).height;
  f.left =
      8 + (plot.y_label.empty() ? 0 : f.label_height + 12) + widest_tick_label(f.left_axis) + 10;
  f.right = plot.width - (f.has_right_axis ? 8 + (plot.y2_label.empty() ? 0 : f.label_height + 12) +
                                                 widest_tick_label(f.right_axis) + 10
                                           : 24);
  f.top = plot.title.empty() ? 16 : 22 + text_size(plot.title, kTitleScale, 2).height;
  f.bottom = plot.height - (f.tick_height + 16 + (plot.x_label.empty() ? 0 : f.label_height + 14));
  if (f.right - f.left < 40 || f.bottom - f.top < 40) {
    throw Error("line plot '" + plot.title + "': size " + std::to_string(plot.width) + " x " +
                std::to_string(plot.height) + " leaves no room for the plot area");
  }
  return f;
}

/// Draws the grid, the ticks and their labels, and the frame.
void draw_line_plot_grid(cv::Mat& image, const LinePlotFrame& f) {
  const int left = f.left, right = f.right, top = f.top, bottom = f.bottom;
  // Grid: minor lines first, then the lines at the labelled ticks of x and the left axis.
  for (const double v : f.left_axis.minor) {
    const int y = static_cast<int>(std::lround(f.py(f.left_axis, v)));
    cv::line(image, {left, y}, {right, y}, kMinorGrid, 1);
  }
  for (size_t i = 0; i < f.x_axis.ticks.size(); ++i) {
    const int x = static_cast<int>(std::lround(f.px(f.x_axis.ticks[i])));
    cv::line(image, {x, top}, {x, bottom}, kGrid, 1);
    cv::line(image, {x, bottom}, {x, bottom + 4}, kFrame, 1);
    const std::string& label = f.x_axis.labels[i];
    put_text(image, label, x - text_size(label, kTickScale).width / 2,
             bottom + 8 + f.tick_height / 2, kTickScale);
  }
  for (size_t i = 0; i < f.left_axis.ticks.size(); ++i) {
    const int y = static_cast<int>(std::lround(f.py(f.left_axis, f.left_axis.ticks[i])));
    cv::line(image, {left, y}, {right, y}, kGrid, 1);
    cv::line(image, {left - 4, y}, {left, y}, kFrame, 1);
    const int w = text_size(f.left_axis.labels[i], kTickScale).width;
    put_text(image, f.left_axis.labels[i], left - 7 - w, y, kTickScale);
  }
  if (f.has_right_axis) {
    for (size_t i = 0; i < f.right_axis.ticks.size(); ++i) {
      const int y = static_cast<int>(std::lround(f.py(f.right_axis, f.right_axis.ticks[i])));
      cv::line(image, {right, y}, {right + 4, y}, kFrame, 1);
      put_text(image, f.right_axis.labels[i], right + 7, y, kTickScale);
    }
  }
  cv::rectangle(image, {left, top}, {right, bottom}, kFrame, 1);
}

/// Draws one unbroken run of a series' points and adds its pixels (the points and 7 between
/// each two) to `occupied`; empties the run.
void draw_series_run(cv::Mat& image, const PlotSeries& s, const cv::Scalar& colour,
                     std::vector<cv::Point2d>& run, std::vector<cv::Point2d>& occupied) {
  if (s.axis == 0) {
    for (size_t i = 1; i < run.size(); ++i) draw_segment(image, run[i - 1], run[i], colour);
  } else {
    draw_dashed(image, run, colour);
  }
  for (const cv::Point2d& p : run) {
    if (s.markers || run.size() == 1) draw_marker(image, p, colour, s.axis);
  }
  for (size_t i = 0; i < run.size(); ++i) {
    occupied.push_back(run[i]);
    if (i == 0) continue;
    for (int j = 1; j < 8; ++j) occupied.push_back(run[i - 1] + (run[i] - run[i - 1]) * (j / 8.0));
  }
  run.clear();
}

/// Draws every series, each broken at unusable points; the drawn pixels, for the legend's
/// placement.
std::vector<cv::Point2d> draw_line_plot_series(cv::Mat& image, const LinePlot& plot,
                                               const LinePlotFrame& f) {
  std::vector<cv::Point2d> occupied;
  for (size_t k = 0; k < plot.series.size(); ++k) {
    const PlotSeries& s = plot.series[k];
    const bool log_scale = plot.log_y && s.axis == 0;
    const Axis& y_axis = s.axis == 0 ? f.left_axis : f.right_axis;
    const cv::Scalar colour = colour_of(k);
    std::vector<cv::Point2d> run;
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!usable(s, i, log_scale)) {
        draw_series_run(image, s, colour, run, occupied);
        continue;
      }
      run.emplace_back(f.px(s.x[i]), f.py(y_axis, log_scale ? std::log10(s.y[i]) : s.y[i]));
    }
    draw_series_run(image, s, colour, run, occupied);
  }
  return occupied;
}

/// The legend box of `box_w` x `box_h`: in the plot-area corner that covers the fewest drawn
/// points (the first such of top right, top left, bottom right, bottom left).
cv::Rect legend_box(const LinePlotFrame& f, int box_w, int box_h,
                    const std::vector<cv::Point2d>& occupied) {
  const int pad = 8;
  const cv::Rect corners[4] = {{f.right - pad - box_w, f.top + pad, box_w, box_h},
                               {f.left + pad, f.top + pad, box_w, box_h},
                               {f.right - pad - box_w, f.bottom - pad - box_h, box_w, box_h},
                               {f.left + pad, f.bottom - pad - box_h, box_w, box_h}};
  cv::Rect box = corners[0];
  size_t fewest = std::numeric_limits<size_t>::max();
  for (const cv::Rect& candidate : corners) {
    const size_t covered = static_cast<size_t>(
        std::count_if(occupied.begin(), occupied.end(), [&](const cv::Point2d& p) {
          return candidate.contains(cv::Point(static_cast<int>(p.x), static_cast<int>(p.y)));
        }));
    if (covered < fewest) {
      fewest = covered;
      box = candidate;
    }
  }
  return box;
}

/// Draws the legend of the labelled series, if any.
void draw_line_plot_legend(cv::Mat& image, const LinePlot& plot, const LinePlotFrame& f,
                           const std::vector<cv::Point2d>& occupied) {
  std::vector<size_t> entries;
  int text_width = 0;
  for (size_t k = 0; k < plot.series.size(); ++k) {
    if (plot.series[k].label.empty()) continue;
    entries.push_back(k);
    text_width = std::max(text_width, text_size(plot.series[k].label, kLabelScale).width);
  }
  if (entries.empty()) return;
  constexpr int kRow = 22, kSample = 28;
  const int box_w = 10 + kSample + 8 + text_width + 10;
  const int box_h = 6 + kRow * static_cast<int>(entries.size()) + 2;
  const cv::Rect box = legend_box(f, box_w, box_h, occupied);
  cv::rectangle(image, box, kBackground, cv::FILLED);
  cv::rectangle(image, box, kLegendBorder, 1);
  for (size_t e = 0; e < entries.size(); ++e) {
    const PlotSeries& s = plot.series[entries[e]];
    const cv::Scalar colour = colour_of(entries[e]);
    const double y = box.y + 6 + kRow * (e + 0.5);
    const cv::Point2d a(box.x + 10, y), b(box.x + 10 + kSample, y);
    if (s.axis == 0) {
      draw_segment(image, a, b, colour);
    } else {
      draw_dashed(image, {a, b}, colour);
    }
    if (s.markers) draw_marker(image, (a + b) * 0.5, colour, s.axis);
    put_text(image, s.label, box.x + 10 + kSample + 8, static_cast<int>(y), kLabelScale);
  }
}

/// Draws the title and the axis labels.
void draw_line_plot_labels(cv::Mat& image, const LinePlot& plot, const LinePlotFrame& f) {
  const int left = f.left, right = f.right, top = f.top, bottom = f.bottom;
  const int label_height = f.label_height;
  if (!plot.title.empty()) {
    const cv::Size size = text_size(plot.title, kTitleScale, 2);
    put_text(image, plot.title, (left + right - size.width) / 2, top / 2 + 1, kTitleScale, 2);
  }
  if (!plot.x_label.empty()) {
    const int w = text_size(plot.x_label, kLabelScale).width;
    put_text(image, plot.x_label, (left + right - w) / 2, plot.height - 8 - label_height / 2,
             kLabelScale);
  }
  if (!plot.y_label.empty()) {
    put_vertical_text(image, plot.y_label, 8 + label_height / 2 + 2, (top + bottom) / 2,
                      kLabelScale);
  }
  if (f.has_right_axis && !plot.y2_label.empty()) {
    put_vertical_text(image, plot.y2_label, plot.width - 8 - label_height / 2 - 2,
                      (top + bottom) / 2, kLabelScale);
  }
}

}  // namespace

std::array<std::uint8_t, 3> series_colour(std::size_t index) {
  // matplotlib's tab10, in its order.
  static const std::array<std::array<std::uint8_t, 3>, 10> kPalette = {{
      {31, 119, 180},   // blue
      {255, 127, 14},   // orange
      {44, 160, 44},    // green
      {214, 39, 40},    // red
      {148, 103, 189},  // purple
      {140, 86, 75},    // brown
      {227, 119, 194},  // pink
      {127, 127, 127},  // grey
      {188, 189, 34},   // olive
      {23, 190, 207},   // cyan
  }};
  return kPalette[index % kPalette.size()];
}

task::Image render_line_plot(const LinePlot& plot) {
  const LinePlotFrame frame = line_plot_frame(plot);
  cv::Mat image(plot.height, plot.width, CV_8UC3, kBackground);
  draw_line_plot_grid(image, frame);
  // Series, each broken at unusable points; keep the drawn pixels for the legend's placement.
  const std::vector<cv::Point2d> occupied = draw_line_plot_series(image, plot, frame);
  // Legend, in the plot-area corner that covers the fewest drawn points.
  draw_line_plot_legend(image, plot, frame, occupied);
  // Title and axis labels.
  draw_line_plot_labels(image, plot, frame);

  task::Image out;
  out.width = plot.width;
  out.height = plot.height;
  out.rgb.assign(image.data, image.data + image.total() * image.elemSize());
  return out;
}

task::Image hstack(const std::vector<task::Image>& images) {
  task::Image out;
  for (size_t i = 0; i < images.size(); ++i) {
    const task::Image& image = images[i];
    if (image.width < 0 || image.height < 0 ||
        image.rgb.size() != static_cast<size_t>(image.width) * image.height * 3) {
      throw Error("hstack: image " + std::to_string(i) + " (" + std::to_string(image.width) +
                  " x " + std::to_string(image.height) + ") has " +
                  std::to_string(image.rgb.size()) + " bytes, not width * height * 3");
    }
    out.width += image.width;
    out.height = std::max(out.height, image.height);
  }
  out.rgb.assign(static_cast<size_t>(out.width) * out.height * 3, 255);
  int x0 = 0;
  for (const task::Image& image : images) {
    for (int y = 0; y < image.height; ++y) {
      const auto row = image.rgb.begin() + static_cast<std::ptrdiff_t>(y) * image.width * 3;
      std::copy(row, row + image.width * 3,
                out.rgb.begin() + (static_cast<std::ptrdiff_t>(y) * out.width + x0) * 3);
    }
    x0 += image.width;
  }
  return out;
}

}  // namespace hcp::eval
