#include "hcp/task/image_io.h"

#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <atomic>
#include <string>
#include <system_error>

#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"

namespace fs = std::filesystem;

namespace hcp::task {
namespace {

void check_image(const Image& image, const std::string& what) {
  if (image.width <= 0 || image.height <= 0) {
    throw Error(what + ": the image is empty (" + std::to_string(image.width) + " x " +
                std::to_string(image.height) + ")");
  }
  const size_t expected = static_cast<size_t>(image.width) * static_cast<size_t>(image.height) * 3;
  if (image.rgb.size() != expected) {
    throw Error(what + ": the image has " + std::to_string(image.rgb.size()) + " bytes, expected " +
                std::to_string(expected) + " for " + std::to_string(image.width) + " x " +
                std::to_string(image.height) + " RGB");
  }
}

// OpenCV writes BGR.
cv::Mat to_bgr(const Image& image) {
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

}  // namespace

void write_png(const fs::path& path, const Image& image) {
  check_image(image, path.string());
  const cv::Mat bgr = to_bgr(image);
  write_path_atomic(path, [&](const fs::path& temporary) {
    bool ok = false;
    try {
      ok = cv::imwrite(temporary.string(), bgr);
    } catch (const cv::Exception& e) {
      throw Error(path.string() + ": cannot write PNG: " + e.what());
    }
    if (!ok) throw Error(path.string() + ": cannot write PNG");
  });
}

struct Mp4Writer::Impl {
  fs::path target;
  fs::path temporary;
  double fps = 0;
  cv::VideoWriter writer;
  int width = 0, height = 0, frames = 0;
  bool closed = false;
};

Mp4Writer::Mp4Writer(fs::path path, double fps) : impl_(std::make_unique<Impl>()) {
  if (!(fps > 0)) throw Error(path.string() + ": frame rate must be positive");
  static std::atomic<int> counter{0};
  impl_->target = std::move(path);
  // The writer picks the container from the extension: the temporary name keeps ".mp4".
  impl_->temporary = impl_->target.parent_path() /
                     ("." + impl_->target.stem().string() + ".tmp-" + std::to_string(::getpid()) +
                      "-" + std::to_string(counter++) + ".mp4");
  impl_->fps = fps;
}

Mp4Writer::~Mp4Writer() {
  if (!impl_->closed) {
    impl_->writer.release();
    std::error_code ignored;
    fs::remove(impl_->temporary, ignored);
  }
}

void Mp4Writer::write(const Image& frame) {
  const std::string name = impl_->target.string();
  if (impl_->closed) throw Error(name + ": the video is already closed");
  check_image(frame, name);
  if (impl_->frames == 0) {
    if (!impl_->target.parent_path().empty()) {
      std::error_code ec;
      fs::create_directories(impl_->target.parent_path(), ec);
      if (ec) throw Error(name + ": cannot create its folder: " + ec.message());
    }
    impl_->width = frame.width;
    impl_->height = frame.height;
    const bool opened = impl_->writer.open(impl_->temporary.string(),
                                           cv::VideoWriter::fourcc('m', 'p', '4', 'v'), impl_->fps,
                                           cv::Size(frame.width, frame.height), true);
    if (!opened) throw Error(name + ": OpenCV cannot open an mp4v video writer (codec missing?)");
  } else if (frame.width != impl_->width || frame.height != impl_->height) {
    throw Error(name + ": frame " + std::to_string(impl_->frames) + " is " +
                std::to_string(frame.width) + " x " + std::to_string(frame.height) +
                ", the video is " + std::to_string(impl_->width) + " x " +
                std::to_string(impl_->height));
  }
  impl_->writer.write(to_bgr(frame));
  ++impl_->frames;
}

void Mp4Writer::close() {
  const std::string name = impl_->target.string();
  if (impl_->closed) return;
  if (impl_->frames == 0) throw Error(name + ": no frame was written");
  impl_->writer.release();
  std::error_code ec;
  fs::rename(impl_->temporary, impl_->target, ec);
  if (ec) {
    fs::remove(impl_->temporary, ec);
    throw Error(name + ": cannot move the finished video into place");
  }
  impl_->closed = true;
}

int Mp4Writer::frames() const { return impl_->frames; }

}  // namespace hcp::task
