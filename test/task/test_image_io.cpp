#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <filesystem>

#include "hcp/core/error.h"
#include "hcp/task/image_io.h"
#include "test/support/temp_dir.h"

namespace fs = std::filesystem;

namespace {

hcp::task::Image gradient(int w, int h, int shift) {
  hcp::task::Image image{w, h, {}};
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      image.rgb.push_back(static_cast<std::uint8_t>((x * 5 + shift) % 256));
      image.rgb.push_back(static_cast<std::uint8_t>(y * 7 % 256));
      image.rgb.push_back(static_cast<std::uint8_t>((x + y) % 256));
    }
  }
  return image;
}

}  // namespace

TEST_CASE("a PNG is written atomically and reads back pixel for pixel", "[image_io]") {
  hcp::test::TempDir dir;
  const hcp::task::Image image = gradient(40, 30, 0);
  const fs::path file = dir.path() / "sub" / "figure.png";
  hcp::task::write_png(file, image);
  const cv::Mat back = cv::imread(file.string(), cv::IMREAD_COLOR);
  REQUIRE(back.cols == 40);
  REQUIRE(back.rows == 30);
  for (int y = 0; y < 30; ++y) {
    for (int x = 0; x < 40; ++x) {
      const cv::Vec3b bgr = back.at<cv::Vec3b>(y, x);
      const size_t i = (static_cast<size_t>(y) * 40 + x) * 3;
      REQUIRE(bgr[2] == image.rgb[i]);  // stored RGB, read back BGR
      REQUIRE(bgr[1] == image.rgb[i + 1]);
      REQUIRE(bgr[0] == image.rgb[i + 2]);
    }
  }
  // A malformed image throws and leaves the previous file and no temporary.
  hcp::task::Image bad = image;
  bad.rgb.pop_back();
  CHECK_THROWS_AS(hcp::task::write_png(file, bad), hcp::Error);
  CHECK(cv::imread(file.string()).cols == 40);
  CHECK(std::distance(fs::directory_iterator(file.parent_path()), fs::directory_iterator()) == 1);
}

TEST_CASE("an mp4 appears on close, or not at all", "[image_io]") {
  hcp::test::TempDir dir;
  const fs::path file = dir.path() / "video.mp4";
  {
    hcp::task::Mp4Writer video(file, 10.0);
    for (int k = 0; k < 12; ++k) video.write(gradient(64, 48, k * 10));
    CHECK(video.frames() == 12);
    CHECK_FALSE(fs::exists(file));  // still being written elsewhere
    CHECK_THROWS_AS(video.write(gradient(32, 48, 0)), hcp::Error);
    video.close();
  }
  REQUIRE(fs::exists(file));
  cv::VideoCapture capture(file.string());
  REQUIRE(capture.isOpened());
  CHECK(capture.get(cv::CAP_PROP_FRAME_WIDTH) == 64);
  CHECK(capture.get(cv::CAP_PROP_FRAME_HEIGHT) == 48);
  int frames = 0;
  cv::Mat frame;
  while (capture.read(frame)) ++frames;
  CHECK(frames == 12);

  const fs::path abandoned = dir.path() / "abandoned.mp4";
  {
    hcp::task::Mp4Writer video(abandoned, 10.0);
    video.write(gradient(64, 48, 0));
  }
  CHECK_FALSE(fs::exists(abandoned));
  CHECK(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()) == 1);
  hcp::task::Mp4Writer empty(dir.path() / "empty.mp4", 10.0);
  CHECK_THROWS_AS(empty.close(), hcp::Error);
}
