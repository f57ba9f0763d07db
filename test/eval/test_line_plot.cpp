// The line-chart renderer: image size, series drawn in their palette colour where the data put
// them, log and right axes, gaps and degenerate series, hstack.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <limits>

#include "hcp/core/error.h"
#include "hcp/eval/line_plot.h"

using hcp::eval::LinePlot;
using hcp::eval::PlotSeries;

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

PlotSeries series(std::vector<double> x, std::vector<double> y, int axis = 0,
                  std::string label = "") {
  PlotSeries s;
  s.label = std::move(label);
  s.x = std::move(x);
  s.y = std::move(y);
  s.axis = axis;
  return s;
}

/// Pixels in [x0, x1) x [y0, y1) within 6 levels per channel of series `index`'s colour.
int colour_pixels(const hcp::task::Image& image, std::size_t index, int x0, int y0, int x1, int y1) {
  const auto colour = hcp::eval::series_colour(index);
  int count = 0;
  for (int y = std::max(0, y0); y < std::min(image.height, y1); ++y) {
    for (int x = std::max(0, x0); x < std::min(image.width, x1); ++x) {
      const std::uint8_t* p = &image.rgb[(static_cast<std::size_t>(y) * image.width + x) * 3];
      bool close = true;
      for (int c = 0; c < 3; ++c) close = close && std::abs(p[c] - colour[c]) <= 6;
      count += close;
    }
  }
  return count;
}

int all_colour_pixels(const hcp::task::Image& image, std::size_t index) {
  return colour_pixels(image, index, 0, 0, image.width, image.height);
}

int non_white_pixels(const hcp::task::Image& image) {
  int count = 0;
  for (std::size_t i = 0; i < image.rgb.size(); i += 3) {
    count += image.rgb[i] != 255 || image.rgb[i + 1] != 255 || image.rgb[i + 2] != 255;
  }
  return count;
}

}  // namespace

TEST_CASE("line_plot: the image has the requested size and is not blank", "[line_plot]") {
  LinePlot plot;
  plot.title = "loss";
  plot.x_label = "step";
  plot.y_label = "loss";
  plot.width = 640;
  plot.height = 400;
  plot.series = {series({0, 1, 2, 3}, {1.0, 0.5, 0.3, 0.2}, 0, "train")};
  const hcp::task::Image image = hcp::eval::render_line_plot(plot);
  CHECK(image.width == 640);
  CHECK(image.height == 400);
  REQUIRE(image.rgb.size() == 640u * 400u * 3u);
  CHECK(image.rgb[0] == 255);  // white background in the corner
  CHECK(non_white_pixels(image) > 2000);
  CHECK(all_colour_pixels(image, 0) > 200);
}

TEST_CASE("line_plot: a rising and a falling line land where their data are", "[line_plot]") {
  LinePlot plot;  // 900 x 560; the plot area covers the middle of the image
  plot.series = {series({0, 1, 2, 3, 4}, {0, 1, 2, 3, 4}),  // rising, colour 0
                 series({0, 4}, {4, 0})};                   // falling, colour 1
  const hcp::task::Image image = hcp::eval::render_line_plot(plot);
  const int w = image.width, h = image.height;
  // Quadrants of the image, leaving out a band around the centre where the lines cross.
  const int left = w / 2 - 60, right = w / 2 + 60, upper = h / 2 - 60, lower = h / 2 + 60;
  CHECK(colour_pixels(image, 0, 0, lower, left, h) > 100);   // rising: lower left
  CHECK(colour_pixels(image, 0, right, 0, w, upper) > 100);  //         upper right
  CHECK(colour_pixels(image, 0, 0, 0, left, upper) == 0);    //         not upper left
  CHECK(colour_pixels(image, 0, right, lower, w, h) == 0);   //         not lower right
  CHECK(colour_pixels(image, 1, 0, 0, left, upper) > 100);   // falling: upper left
  CHECK(colour_pixels(image, 1, right, lower, w, h) > 100);  //          lower right
  CHECK(colour_pixels(image, 1, 0, lower, left, h) == 0);
  CHECK(colour_pixels(image, 1, right, 0, w, upper) == 0);
}

TEST_CASE("line_plot: right axis, legend and log scale", "[line_plot]") {
  LinePlot plot;
  plot.title = "sweep";
  plot.x_label = "NFE";
  plot.y_label = "success";
  plot.y2_label = "entropy (bits)";
  plot.series = {series({1, 5, 25}, {0.5, 0.8, 0.9}, 0, "success"),
                 series({1, 5, 25}, {0.0, 1.2, 2.1}, 1, "entropy")};
  const hcp::task::Image image = hcp::eval::render_line_plot(plot);
  CHECK(all_colour_pixels(image, 0) > 200);
  CHECK(all_colour_pixels(image, 1) > 100);  // dashed, with square markers

  LinePlot log_plot;
  log_plot.log_y = true;
  // Zero and negative losses cannot be shown on a log axis: gaps.
  log_plot.series = {series({0, 1, 2, 3, 4, 5}, {1.0, 0.1, 0.0, -1.0, 0.01, 0.001}, 0, "loss")};
  const hcp::task::Image log_image = hcp::eval::render_line_plot(log_plot);
  // Equal ratios are equal distances: 1 -> 0.1 falls as far as 0.01 -> 0.001, so the first
  // segment (x 0..1, upper left) and the last (x 4..5, lower right) are both drawn.
  const int w = log_image.width, h = log_image.height;
  CHECK(colour_pixels(log_image, 0, 0, 0, w / 3, h / 2) > 50);
  CHECK(colour_pixels(log_image, 0, 2 * w / 3, h / 2, w, h) > 50);
}

TEST_CASE("line_plot: empty, single-point, constant and all-NaN series", "[line_plot]") {
  LinePlot empty;  // no series at all
  CHECK(hcp::eval::render_line_plot(empty).rgb.size() == 900u * 560u * 3u);

  LinePlot plot;
  plot.series = {series({}, {}, 0, "empty"), series({kNaN, 1, 2}, {0, kNaN, kNaN}, 0, "all gaps"),
                 series({2}, {3}, 0, "single")};
  plot.series[2].markers = false;  // an isolated point still gets its marker
  const hcp::task::Image image = hcp::eval::render_line_plot(plot);
  CHECK(all_colour_pixels(image, 2) > 20);

  LinePlot constant;
  constant.series = {series({0, 1, 2}, {0.5, 0.5, 0.5})};
  CHECK(all_colour_pixels(hcp::eval::render_line_plot(constant), 0) > 200);

  LinePlot zero;
  zero.log_y = true;
  zero.series = {series({0, 1}, {0, 0}), series({0, 1}, {kNaN, kNaN}, 1)};
  CHECK_NOTHROW(hcp::eval::render_line_plot(zero));

  LinePlot gap;  // a NaN in the middle splits the line but keeps both halves
  gap.series = {series({0, 1, 2, 3, 4}, {0, 1, kNaN, 3, 4})};
  const hcp::task::Image gap_image = hcp::eval::render_line_plot(gap);
  CHECK(colour_pixels(gap_image, 0, 0, gap_image.height / 2, gap_image.width / 3,
                      gap_image.height) > 50);
  CHECK(colour_pixels(gap_image, 0, 2 * gap_image.width / 3, 0, gap_image.width,
                      gap_image.height / 2) > 50);
}

TEST_CASE("line_plot: invalid input is rejected", "[line_plot]") {
  LinePlot mismatched;
  mismatched.series = {series({0, 1}, {0})};
  CHECK_THROWS_AS(hcp::eval::render_line_plot(mismatched), hcp::Error);
  LinePlot third_axis;
  third_axis.series = {series({0}, {0}, 2)};
  CHECK_THROWS_AS(hcp::eval::render_line_plot(third_axis), hcp::Error);
  LinePlot tiny;
  tiny.width = 50;
  CHECK_THROWS_AS(hcp::eval::render_line_plot(tiny), hcp::Error);
}

TEST_CASE("line_plot: hstack puts images side by side, top-aligned", "[line_plot]") {
  hcp::task::Image a{2, 2, std::vector<std::uint8_t>(2 * 2 * 3, 0)};    // black 2 x 2
  hcp::task::Image b{3, 1, std::vector<std::uint8_t>(3 * 1 * 3, 100)};  // grey 3 x 1
  const hcp::task::Image both = hcp::eval::hstack({a, b});
  CHECK(both.width == 5);
  CHECK(both.height == 2);
  REQUIRE(both.rgb.size() == 5u * 2u * 3u);
  const auto at = [&](int x, int y) { return both.rgb[(static_cast<std::size_t>(y) * 5 + x) * 3]; };
  CHECK(at(0, 0) == 0);
  CHECK(at(1, 1) == 0);
  CHECK(at(2, 0) == 100);
  CHECK(at(4, 0) == 100);
  CHECK(at(2, 1) == 255);  // below the shorter image: white

  CHECK(hcp::eval::hstack({}).width == 0);
  hcp::task::Image broken{4, 4, {}};
  CHECK_THROWS_AS(hcp::eval::hstack({a, broken}), hcp::Error);

  LinePlot plot;
  plot.width = 300;
  plot.height = 200;
  const hcp::task::Image plots =
      hcp::eval::hstack({hcp::eval::render_line_plot(plot), hcp::eval::render_line_plot(plot)});
  CHECK(plots.width == 600);
  CHECK(plots.height == 200);
}
