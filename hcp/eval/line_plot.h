// A small line-chart renderer for the figures of an experiment: sweep plots (success and entropy
// vs NFE, on two y axes) and training curves (loss vs step, log scale). OpenCV draws inside only;
// the result is a plain RGB task::Image, written with task::write_png.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "hcp/task/env.h"

namespace hcp::eval {

struct PlotSeries {
  std::string label;         ///< legend text; a series without a label has no legend entry
  std::vector<double> x, y;  ///< same length; a point with a non-finite x or y is a gap
  int axis = 0;  ///< 0 = left y axis (solid line, round markers), 1 = right (dashed, squares)
  bool markers = true;  ///< a marker at each point (an isolated point always gets one)
};

struct LinePlot {
  std::string title;     ///< above the plot; may be empty
  std::string x_label;   ///< under the x axis; may be empty
  std::string y_label;   ///< left of the left y axis; may be empty
  std::string y2_label;  ///< right of the right y axis, drawn only when a series has axis 1
  std::vector<PlotSeries> series;
  bool log_y = false;  ///< log10 scale on the left axis; non-positive values are then gaps
  int width = 900;     ///< image size in pixels, at least 160 x 120
  int height = 560;
};

/// White background, a framed plot area with a grid at "nice" ticks (1-2-5 steps; on a log axis
/// 1-2-5 times the decades, or decades over more than two) and their labels (a linear axis spans
/// the data, a log axis reaches the nearest tick either side), the series in the palette's colours
/// by index, a legend box in the corner with the fewest data points, the title and the axis labels.
/// An axis without data spans 0..1; constant data get a padded range. Throws hcp::Error for a size
/// below 160 x 120 or a series whose x and y differ in length or whose axis is not 0 or 1.
task::Image render_line_plot(const LinePlot& plot);

/// Images side by side, left to right, e.g. the teacher's and the student's loss curves. Images
/// of different heights are top-aligned on white. No image: an empty Image. Throws hcp::Error
/// for a malformed image (rgb size not width * height * 3).
task::Image hstack(const std::vector<task::Image>& images);

/// The RGB colour of series `index` (a tab10-like palette of 10 colours, repeating).
std::array<std::uint8_t, 3> series_colour(std::size_t index);

}  // namespace hcp::eval
